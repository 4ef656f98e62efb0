//! The nine mouth shapes drawn as SVG in the Preston Blair style Rhubarb Lip Sync's shapes
//! follow (Rhubarb's README describes each): A closed (M B P), B slightly open with clenched
//! teeth (most consonants, EE), C open (EH AE), D wide open (AA), E slightly rounded (AO ER),
//! F puckered (UW OW W), G upper teeth on the lower lip (F V), H the tongue raised behind the
//! upper teeth (long L), X at rest.
//!
//! Each drawing is a 200 × 120 view box: lips, the dark mouth opening, teeth and tongue.

use crate::lipsync::Shape;

const LIP: &str = "#b5474b";
const LIP_LINE: &str = "#6d1f28";
const CAVITY: &str = "#3b0d18";
const TEETH: &str = "#fbfbf5";
const TONGUE: &str = "#d9677a";

/// What Rhubarb's documentation calls each shape.
pub fn description(shape: Shape) -> &'static str {
    match shape {
        Shape::A => "closed mouth (M B P)",
        Shape::B => "slightly open, clenched teeth (K S T EE)",
        Shape::C => "open mouth (EH AE)",
        Shape::D => "wide open mouth (AA)",
        Shape::E => "slightly rounded (AO ER)",
        Shape::F => "puckered lips (UW OW W)",
        Shape::G => "upper teeth on the lower lip (F V)",
        Shape::H => "tongue raised behind the upper teeth (L)",
        Shape::X => "at rest",
    }
}

/// An open mouth: lips around an opening `half_width` wide each side of x = 100 and
/// `open_px` tall, centred at y = 60; `upper_teeth` and `lower_teeth` are the teeth bands'
/// heights, `tongue` the tongue's height (0 for none), `tongue_up` raises its tip to the
/// upper teeth.
struct Open {
    half_width: f64,
    open_px: f64,
    lip_px: f64,
    upper_teeth: f64,
    lower_teeth: f64,
    tongue: f64,
    tongue_up: bool,
}

fn open_mouth(m: &Open) -> String {
    let (cx, cy) = (100.0, 60.0);
    let (w, h) = (m.half_width, m.open_px / 2.0);
    let lip = m.lip_px;
    // Outer lips: a lens a lip's thickness around the opening.
    let outer = format!(
        "M{:.1},{cy:.1} C{:.1},{:.1} {:.1},{:.1} {cx:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{cy:.1} C{:.1},{:.1} {:.1},{:.1} {cx:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{cy:.1} Z",
        cx - w - lip,
        cx - w - lip,
        cy - h - lip * 0.9,
        cx - w * 0.5,
        cy - h - lip * 1.3,
        cy - h - lip,
        cx + w * 0.5,
        cy - h - lip * 1.3,
        cx + w + lip,
        cy - h - lip * 0.9,
        cx + w + lip,
        cx + w + lip,
        cy + h + lip * 1.1,
        cx + w * 0.5,
        cy + h + lip * 1.5,
        cy + h + lip * 1.2,
        cx - w * 0.5,
        cy + h + lip * 1.5,
        cx - w - lip,
        cy + h + lip * 1.1,
        cx - w - lip,
    );
    let opening = format!(
        "M{:.1},{cy:.1} C{:.1},{:.1} {:.1},{:.1} {cx:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{cy:.1} C{:.1},{:.1} {:.1},{:.1} {cx:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{cy:.1} Z",
        cx - w,
        cx - w * 0.8,
        cy - h,
        cx - w * 0.45,
        cy - h,
        cy - h,
        cx + w * 0.45,
        cy - h,
        cx + w * 0.8,
        cy - h,
        cx + w,
        cx + w * 0.8,
        cy + h,
        cx + w * 0.45,
        cy + h,
        cy + h,
        cx - w * 0.45,
        cy + h,
        cx - w * 0.8,
        cy + h,
        cx - w,
    );
    let mut inside = String::new();
    if m.tongue > 0.0 {
        if m.tongue_up {
            // The tip pressed up behind the upper teeth (L).
            inside.push_str(&format!(
                r#"<path d="M{:.1},{:.1} Q{cx:.1},{:.1} {:.1},{:.1} L{:.1},{:.1} Q{cx:.1},{:.1} {:.1},{:.1} Z" fill="{TONGUE}"/>"#,
                cx - w * 0.7,
                cy + h,
                cy - h * 0.2,
                cx - w * 0.1,
                cy - h + m.upper_teeth,
                cx + w * 0.1,
                cy - h + m.upper_teeth,
                cy - h * 0.2,
                cx + w * 0.7,
                cy + h,
            ));
        } else {
            inside.push_str(&format!(
                r#"<ellipse cx="{cx:.1}" cy="{:.1}" rx="{:.1}" ry="{:.1}" fill="{TONGUE}"/>"#,
                cy + h,
                w * 0.65,
                m.tongue,
            ));
        }
    }
    if m.upper_teeth > 0.0 {
        inside.push_str(&format!(
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{TEETH}"/>"#,
            cx - w,
            cy - h - 1.0,
            2.0 * w,
            m.upper_teeth + 1.0,
        ));
    }
    if m.lower_teeth > 0.0 {
        inside.push_str(&format!(
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{TEETH}"/>"#,
            cx - w,
            cy + h - m.lower_teeth,
            2.0 * w,
            m.lower_teeth + 1.0,
        ));
        if m.upper_teeth > 0.0 {
            // Clenched: the seam where the rows meet.
            inside.push_str(&format!(
                r#"<path d="M{:.1},{:.1} L{:.1},{:.1}" stroke="{LIP_LINE}" stroke-width="1"/>"#,
                cx - w,
                cy - h + m.upper_teeth,
                cx + w,
                cy - h + m.upper_teeth,
            ));
        }
    }
    let id = format!("o{}{}", m.half_width as u32, m.open_px as u32);
    format!(
        r#"<path d="{outer}" fill="{LIP}" stroke="{LIP_LINE}" stroke-width="2"/><clipPath id="{id}"><path d="{opening}"/></clipPath><path d="{opening}" fill="{CAVITY}"/><g clip-path="url(#{id})">{inside}</g><path d="{opening}" fill="none" stroke="{LIP_LINE}" stroke-width="2"/>"#
    )
}

/// The drawing of one shape (the inner SVG elements).
fn drawing(shape: Shape) -> String {
    let open = |half_width, open_px, lip_px, upper_teeth, lower_teeth, tongue| Open {
        half_width,
        open_px,
        lip_px,
        upper_teeth,
        lower_teeth,
        tongue,
        tongue_up: false,
    };
    match shape {
        // Lips pressed together: one lip band, a dark seam, the corners pushed in.
        Shape::A => format!(
            r#"<path d="M42,60 C60,44 80,46 100,49 C120,46 140,44 158,60 C140,76 120,78 100,75 C80,78 60,76 42,60 Z" fill="{LIP}" stroke="{LIP_LINE}" stroke-width="2"/><path d="M44,60 C70,57 130,57 156,60" fill="none" stroke="{LIP_LINE}" stroke-width="3" stroke-linecap="round"/>"#
        ),
        Shape::B => open_mouth(&open(52.0, 16.0, 9.0, 8.0, 8.0, 0.0)),
        Shape::C => open_mouth(&open(50.0, 34.0, 9.0, 9.0, 0.0, 8.0)),
        Shape::D => open_mouth(&open(48.0, 58.0, 9.0, 10.0, 0.0, 12.0)),
        Shape::E => open_mouth(&open(34.0, 36.0, 11.0, 7.0, 0.0, 8.0)),
        Shape::F => open_mouth(&open(17.0, 16.0, 14.0, 0.0, 0.0, 0.0)),
        // Upper teeth resting on the tucked-in lower lip.
        Shape::G => format!(
            r#"<path d="M44,58 C62,38 82,40 100,43 C118,40 138,38 156,58 C140,62 120,62 100,62 C80,62 60,62 44,58 Z" fill="{LIP}" stroke="{LIP_LINE}" stroke-width="2"/><path d="M56,56 C75,50 125,50 144,56 L144,66 C125,68 75,68 56,66 Z" fill="{TEETH}" stroke="{LIP_LINE}" stroke-width="1"/><path d="M48,64 C66,64 134,64 152,64 C138,82 118,84 100,84 C82,84 62,82 48,64 Z" fill="{LIP}" stroke="{LIP_LINE}" stroke-width="2"/>"#
        ),
        Shape::H => open_mouth(&Open {
            tongue_up: true,
            ..open(48.0, 38.0, 9.0, 8.0, 0.0, 10.0)
        }),
        // Relaxed: narrower than A, a soft closed line.
        Shape::X => format!(
            r#"<path d="M52,61 C68,50 84,52 100,54 C116,52 132,50 148,61 C132,70 116,72 100,70 C84,72 68,70 52,61 Z" fill="{LIP}" stroke="{LIP_LINE}" stroke-width="2"/><path d="M54,61 C76,60 124,60 146,61" fill="none" stroke="{LIP_LINE}" stroke-width="2" stroke-linecap="round"/>"#
        ),
    }
}

/// One shape as a standalone `<svg>` element, with class `m-<letter>` and
/// `data-for="<letter>"` (the page shows the one its mouth's `data-shape` names).
pub fn mouth_svg(shape: Shape) -> String {
    let letter = shape.letter();
    format!(
        r##"<svg class="m-{letter}" data-for="{letter}" viewBox="0 0 200 120" role="img" aria-label="{letter}: {}" xmlns="http://www.w3.org/2000/svg"><rect x="0" y="0" width="200" height="120" rx="18" fill="#f2c7a5"/>{}</svg>"##,
        description(shape),
        drawing(shape)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nine_distinct_drawings_each_named_and_balanced() {
        let all: Vec<String> = Shape::ALL.iter().map(|&s| mouth_svg(s)).collect();
        for (svg, shape) in all.iter().zip(Shape::ALL) {
            assert!(
                svg.starts_with("<svg") && svg.ends_with("</svg>"),
                "{shape}"
            );
            assert!(svg.contains(&format!(r#"data-for="{shape}""#)), "{shape}");
            // Every element opened is closed (the page inlines them).
            for tag in ["svg", "g", "clipPath"] {
                let opened = svg.matches(&format!("<{tag} ")).count()
                    + svg.matches(&format!("<{tag}>")).count();
                assert_eq!(
                    opened,
                    svg.matches(&format!("</{tag}>")).count(),
                    "{shape} {tag}"
                );
            }
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{shape}");
        }
        let mut bodies: Vec<String> = Shape::ALL.iter().map(|&s| drawing(s)).collect();
        bodies.sort();
        bodies.dedup();
        assert_eq!(bodies.len(), 9);
        // Clip paths are shared by id only between identical openings.
        let ids: Vec<String> = all
            .iter()
            .filter_map(|s| s.split("clipPath id=\"").nth(1))
            .map(|s| s.split('"').next().unwrap().to_string())
            .collect();
        let mut unique = ids.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), ids.len(), "{ids:?}");
    }

    #[test]
    fn each_shape_shows_what_its_sounds_show() {
        // Teeth show in B (both rows) and G (upper, on the lip); D shows the tongue.
        assert_eq!(drawing(Shape::B).matches(TEETH).count(), 2);
        assert!(drawing(Shape::G).contains(TEETH));
        assert!(drawing(Shape::D).contains(TONGUE));
        assert!(!drawing(Shape::A).contains(CAVITY) && !drawing(Shape::X).contains(CAVITY));
    }
}
