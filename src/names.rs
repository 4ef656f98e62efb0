//! The names of the settings' enums: one macro gives each enum its list of values, the name a
//! value has on the command line and in files, and a case-insensitive `FromStr` whose error
//! names the setting and lists the choices.

/// `named_values!(Type, "setting", { Variant => "name", ... })`: `Type::ALL` (in the order the
/// help lists them), `Type::name()` and `FromStr` (an [`crate::Error::Invalid`] that lists the
/// names).
macro_rules! named_values {
    ($ty:ident, $setting:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in the order the help lists them.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// The name used on the command line and in files.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::str::FromStr for $ty {
            type Err = crate::error::Error;
            fn from_str(s: &str) -> crate::error::Result<Self> {
                Self::ALL
                    .into_iter()
                    .find(|v| v.name().eq_ignore_ascii_case(s))
                    .ok_or_else(|| {
                        crate::error::Error::invalid(
                            $setting,
                            s,
                            format!("expected one of {}", Self::ALL.map(Self::name).join(", ")),
                        )
                    })
            }
        }
    };
}

pub(crate) use named_values;

#[cfg(test)]
mod tests {
    use crate::WindowKind;
    use crate::synth::{Excitation, Mix, PulseShape, ReverbKind};

    /// Every name parses back to its value in any case, and a wrong name is an error that names
    /// the setting and lists every choice.
    #[test]
    fn names_round_trip_and_errors_list_the_choices() {
        fn check<T>(setting: &str, all: &[T])
        where
            T: Copy + PartialEq + std::fmt::Debug + std::str::FromStr<Err = crate::Error>,
            T: Named,
        {
            for &v in all {
                assert_eq!(v.name_of().parse::<T>().unwrap(), v);
                assert_eq!(v.name_of().to_uppercase().parse::<T>().unwrap(), v);
            }
            let err = "no-such-thing".parse::<T>().unwrap_err().to_string();
            assert!(err.contains(setting), "{err}");
            for &v in all {
                assert!(err.contains(v.name_of()), "{err}");
            }
        }
        trait Named {
            fn name_of(self) -> &'static str;
        }
        macro_rules! named {
            ($($t:ty),*) => {$(impl Named for $t { fn name_of(self) -> &'static str { self.name() } })*};
        }
        named!(WindowKind, Excitation, Mix, PulseShape, ReverbKind);
        check("window", &WindowKind::ALL);
        check("excitation", &Excitation::ALL);
        check("mix", &Mix::ALL);
        check("pulse shape", &PulseShape::ALL);
        check("reverb", &ReverbKind::ALL);
        assert_eq!(Mix::ALL.map(Mix::name), ["bands", "none"]);
    }

    /// The command line's names (clap's, with the `cli` feature) are the enums' own names, so
    /// `--classifier`, `--decoder` and both `-f`s parse what `name()` prints and the metadata says.
    #[cfg(feature = "cli")]
    #[test]
    fn command_line_names_are_the_named_values() {
        use clap::ValueEnum;
        fn check<T: ValueEnum + Copy + std::fmt::Debug>(all: &[T], name: fn(T) -> &'static str) {
            assert_eq!(T::value_variants().len(), all.len());
            for &v in all {
                let cli = v.to_possible_value().expect("no hidden values");
                assert_eq!(cli.get_name(), name(v), "{v:?}");
            }
        }
        check(
            &crate::lipsync::ClassifierKind::ALL,
            crate::lipsync::ClassifierKind::name,
        );
        check(
            &crate::lipsync::DecoderKind::ALL,
            crate::lipsync::DecoderKind::name,
        );
        check(
            &crate::lipsync::export::Format::ALL,
            crate::lipsync::export::Format::name,
        );
        use crate::analysis::export::FrameFormat;
        check(&FrameFormat::ALL, FrameFormat::name);
    }
}
