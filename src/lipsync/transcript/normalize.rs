//! Text → the words a speaker says: case, punctuation, hyphens, apostrophes, letters outside
//! ASCII, numbers, abbreviations and symbols, each word with the byte span of the text it came
//! from.
//!
//! Three passes: every character is folded to ASCII where it has an ASCII reading (é → e,
//! ß → ss, curly quotes and dashes, full-width forms: `fold_table.rs`, NFKD without combining
//! marks, made by `scripts/make_fold_table.py`); the folded characters are scanned into tokens
//! (words, dotted acronyms, abbreviations with their period, numbers with their sign, currency
//! and suffix, times, symbols); the tokens are read out as words, with the context a reading
//! needs (the words around "St." and "Dr.", a unit after a number, "million" after "$5").
//! Anything with no reading (emoji, letters of other scripts, stray symbols) is skipped with a
//! note, never an error.

use std::ops::Range;

use super::fold_table::FOLD;

/// One spoken word.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Spoken {
    /// Lower-case ASCII letters and apostrophes, spelled as the dictionary spells words
    /// (`doctor`, `don't`, `nineteen`); for a letter name, the letter alone (`u`).
    pub(crate) text: String,
    /// Byte range of the input it was read from (a number's words share the number's span).
    pub(crate) span: Range<usize>,
    /// Whether this is the name of a letter (spelled acronyms: "FBI" unknown → f b i, "U.S.").
    pub(crate) letter: bool,
}

/// The words of a text and what was skipped.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Normalized {
    /// The spoken words in order.
    pub(crate) words: Vec<Spoken>,
    /// One line for each stretch of text that was skipped, naming it and its bytes.
    pub(crate) notes: Vec<String>,
}

/// Folded stand-in for a letter of another script (skipped with a note).
const FOREIGN: char = '\u{1}';
/// Folded stand-in for a symbol with no reading (skipped with a note).
const UNKNOWN: char = '\u{2}';

/// A folded character and the bytes of the input it stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FChar {
    c: char,
    start: usize,
    end: usize,
}

/// Combining marks (U+0300–036F and the other combining blocks): dropped after folding.
fn is_combining(c: char) -> bool {
    matches!(c,
        '\u{0300}'..='\u{036f}'
        | '\u{1ab0}'..='\u{1aff}'
        | '\u{1dc0}'..='\u{1dff}'
        | '\u{20d0}'..='\u{20ff}'
        | '\u{fe20}'..='\u{fe2f}')
}

/// Characters with no width or sound: joiners, direction marks, soft hyphen, variation
/// selectors, byte-order mark.
fn is_invisible(c: char) -> bool {
    matches!(c,
        '\u{00ad}'
        | '\u{200b}'..='\u{200f}'
        | '\u{202a}'..='\u{202e}'
        | '\u{2060}'..='\u{206f}'
        | '\u{fe00}'..='\u{fe0f}'
        | '\u{feff}'
        | '\u{e0100}'..='\u{e01ef}')
}

/// The symbols outside ASCII that the reader knows.
const KNOWN_SYMBOLS: &str = "€£¥¢°×÷±½¼¾";

fn fold(text: &str) -> Vec<FChar> {
    let mut out: Vec<FChar> = Vec::with_capacity(text.len());
    for (start, ch) in text.char_indices() {
        let end = start + ch.len_utf8();
        let mut push = |c: char| out.push(FChar { c, start, end });
        if ch.is_ascii() {
            push(if ch.is_ascii_control() { ' ' } else { ch });
            continue;
        }
        if is_combining(ch) || is_invisible(ch) {
            // Part of the character before it (é written e + U+0301, an emoji's selector).
            if let Some(last) = out.last_mut().filter(|l| l.end == start) {
                last.end = end;
            }
            continue;
        }
        if ch.is_whitespace() {
            push(' ');
            continue;
        }
        if let Ok(i) = FOLD.binary_search_by_key(&ch, |&(c, _)| c) {
            FOLD[i].1.chars().for_each(push);
            continue;
        }
        match ch {
            '\u{2018}' | '\u{2019}' | '\u{201a}' | '\u{201b}' | '\u{2032}' | '\u{2035}'
            | '\u{02bc}' | '\u{02b9}' | '\u{00b4}' => push('\''),
            '\u{201c}' | '\u{201d}' | '\u{201e}' | '\u{201f}' | '\u{2033}' | '\u{00ab}'
            | '\u{00bb}' | '\u{2039}' | '\u{203a}' => push('"'),
            '\u{2010}'..='\u{2015}' | '\u{2212}' | '\u{fe63}' => push('-'),
            '\u{2026}' => "...".chars().for_each(push),
            '\u{00b7}' | '\u{2022}' | '\u{00a1}' | '\u{00bf}' => push(' '),
            // Full-width punctuation (the full-width letters and digits are in FOLD).
            '\u{ff01}'..='\u{ff5e}' => push(char::from_u32(ch as u32 - 0xfee0).unwrap_or(' ')),
            c if KNOWN_SYMBOLS.contains(c) => push(c),
            c if c.is_alphanumeric() => push(FOREIGN),
            _ => push(UNKNOWN),
        }
    }
    out
}

/// A number as written.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
struct Num {
    /// Integer digits, thousands separators removed (empty for ".5").
    int: String,
    /// Digits after the decimal point.
    frac: Option<String>,
    /// Written with thousands separators ("1,000").
    grouped: bool,
    negative: bool,
    /// `$ £ € ¥` written before it.
    currency: Option<char>,
    suffix: Suffix,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Suffix {
    #[default]
    None,
    /// 1st 22nd 103rd 4th.
    Ordinal,
    /// 1990s 80's.
    Plural,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Kind {
    /// ASCII letters with apostrophes inside, case kept.
    Word(String),
    /// A word whose abbreviation period was taken with it ("Dr.").
    Abbrev(String),
    /// Single letters with periods ("U.S.", "e.g.", "a.m."): each letter and its bytes.
    Dotted(Vec<FChar>),
    Number(Num),
    Time {
        hours: u64,
        minutes: u64,
        seconds: Option<u64>,
    },
    Sym(char),
    /// A run of characters with no reading.
    Skipped {
        foreign: bool,
    },
}

#[derive(Clone, Debug)]
struct Tok {
    kind: Kind,
    start: usize,
    end: usize,
    /// Whitespace (or the start of the text) before it.
    space_before: bool,
}

/// Abbreviations whose period belongs to them.
const PERIOD_ABBREVIATIONS: &[&str] = &[
    "mr", "mrs", "ms", "dr", "st", "jr", "sr", "prof", "mt", "ave", "blvd", "rd", "co", "inc",
    "ltd", "corp", "dept", "etc", "vs", "approx", "no", "nos", "jan", "feb", "mar", "apr", "jun",
    "jul", "aug", "sep", "sept", "oct", "nov", "dec", "fig", "vol", "gen", "gov", "sen", "lt",
    "capt", "sgt", "col", "est",
];

fn abbreviation_words(lower: &str) -> Option<&'static [&'static str]> {
    Some(match lower {
        "mr" => &["mister"],
        "mrs" => &["missus"],
        "ms" => &["miz"],
        "jr" => &["junior"],
        "sr" => &["senior"],
        "prof" => &["professor"],
        "mt" => &["mount"],
        "ave" => &["avenue"],
        "blvd" => &["boulevard"],
        "rd" => &["road"],
        "co" => &["company"],
        "inc" => &["incorporated"],
        "ltd" => &["limited"],
        "corp" => &["corporation"],
        "dept" => &["department"],
        "etc" => &["et", "cetera"],
        "vs" => &["versus"],
        "approx" => &["approximately"],
        "jan" => &["january"],
        "feb" => &["february"],
        "mar" => &["march"],
        "apr" => &["april"],
        "jun" => &["june"],
        "jul" => &["july"],
        "aug" => &["august"],
        "sep" | "sept" => &["september"],
        "oct" => &["october"],
        "nov" => &["november"],
        "dec" => &["december"],
        "fig" => &["figure"],
        "vol" => &["volume"],
        "gen" => &["general"],
        "gov" => &["governor"],
        "sen" => &["senator"],
        "lt" => &["lieutenant"],
        "capt" => &["captain"],
        "sgt" => &["sergeant"],
        "col" => &["colonel"],
        "est" => &["established"],
        _ => return None,
    })
}

/// Units read after a number: (abbreviation, singular, plural).
const UNITS: &[(&str, &[&str], &[&str])] = &[
    ("kg", &["kilogram"], &["kilograms"]),
    ("km", &["kilometer"], &["kilometers"]),
    ("cm", &["centimeter"], &["centimeters"]),
    ("mm", &["millimeter"], &["millimeters"]),
    ("lb", &["pound"], &["pounds"]),
    ("lbs", &["pound"], &["pounds"]),
    ("oz", &["ounce"], &["ounces"]),
    ("ft", &["foot"], &["feet"]),
    ("mph", &["mile", "per", "hour"], &["miles", "per", "hour"]),
    (
        "kph",
        &["kilometer", "per", "hour"],
        &["kilometers", "per", "hour"],
    ),
    ("hz", &["hertz"], &["hertz"]),
    ("khz", &["kilohertz"], &["kilohertz"]),
    ("kb", &["kilobyte"], &["kilobytes"]),
    ("mb", &["megabyte"], &["megabytes"]),
    ("gb", &["gigabyte"], &["gigabytes"]),
    ("ms", &["millisecond"], &["milliseconds"]),
];

/// Dotted abbreviations read as words; other dotted letters are spelled.
fn dotted_words(key: &str) -> Option<&'static [&'static str]> {
    Some(match key {
        "e.g." | "e.g" => &["for", "example"],
        "i.e." | "i.e" => &["that", "is"],
        "a.k.a." | "a.k.a" => &["also", "known", "as"],
        _ => return None,
    })
}

fn is_letter(f: Option<&FChar>) -> bool {
    f.is_some_and(|f| f.c.is_ascii_alphabetic())
}

fn is_digit(f: Option<&FChar>) -> bool {
    f.is_some_and(|f| f.c.is_ascii_digit())
}

fn char_at(f: &[FChar], i: usize) -> Option<char> {
    f.get(i).map(|f| f.c)
}

fn scan(f: &[FChar]) -> Vec<Tok> {
    let mut toks = Vec::new();
    let mut i = 0;
    let mut space = true;
    while i < f.len() {
        let c = f[i].c;
        if c == ' ' {
            space = true;
            i += 1;
            continue;
        }
        let start = i;
        let prev_alnum = i > 0 && f[i - 1].c.is_ascii_alphanumeric();
        let (kind, next) = if c.is_ascii_alphabetic() {
            scan_word(f, i)
        } else if c.is_ascii_digit() || (c == '.' && is_digit(f.get(i + 1)) && !prev_alnum) {
            scan_number(f, i, Num::default())
        } else if c == '-'
            && !prev_alnum
            && !matches!(char_at(f, i.wrapping_sub(1)), Some(')' | ']' | '.'))
            && starts_number(f, i + 1)
        {
            let sign = Num {
                negative: true,
                ..Num::default()
            };
            scan_signed(f, i + 1, sign)
        } else if "$£€¥".contains(c) && is_digit_or_point(f, i + 1) {
            let cur = Num {
                currency: Some(c),
                ..Num::default()
            };
            scan_number(f, i + 1, cur)
        } else if c == FOREIGN || c == UNKNOWN {
            let mut j = i;
            while char_at(f, j) == Some(c) {
                j += 1;
            }
            (
                Kind::Skipped {
                    foreign: c == FOREIGN,
                },
                j,
            )
        } else {
            (Kind::Sym(c), i + 1)
        };
        toks.push(Tok {
            kind,
            start: f[start].start,
            end: f[next - 1].end,
            space_before: space,
        });
        space = false;
        i = next;
    }
    toks
}

fn is_digit_or_point(f: &[FChar], i: usize) -> bool {
    is_digit(f.get(i)) || (char_at(f, i) == Some('.') && is_digit(f.get(i + 1)))
}

/// Whether a number (maybe after a currency sign) starts at `i`.
fn starts_number(f: &[FChar], i: usize) -> bool {
    is_digit_or_point(f, i)
        || (char_at(f, i).is_some_and(|c| "$£€¥".contains(c)) && is_digit_or_point(f, i + 1))
}

/// A number after its minus sign, with a currency sign between them ("-$5").
fn scan_signed(f: &[FChar], i: usize, mut num: Num) -> (Kind, usize) {
    match char_at(f, i) {
        Some(c) if "$£€¥".contains(c) => {
            num.currency = Some(c);
            scan_number(f, i + 1, num)
        }
        _ => scan_number(f, i, num),
    }
}

fn scan_digits(f: &[FChar], mut j: usize, into: &mut String) -> usize {
    while let Some(c) = char_at(f, j).filter(char::is_ascii_digit) {
        into.push(c);
        j += 1;
    }
    j
}

fn scan_number(f: &[FChar], i: usize, mut num: Num) -> (Kind, usize) {
    let mut j = scan_digits(f, i, &mut num.int);
    // Thousands separators: groups of exactly three digits.
    if (1..=3).contains(&num.int.len()) {
        while char_at(f, j) == Some(',')
            && (1..=3).all(|k| is_digit(f.get(j + k)))
            && !is_digit(f.get(j + 4))
        {
            j = scan_digits(f, j + 1, &mut num.int);
            num.grouped = true;
        }
    }
    // A time: h:mm or h:mm:ss.
    if !num.grouped
        && num.currency.is_none()
        && !num.negative
        && (1..=2).contains(&num.int.len())
        && let Some((minutes, seconds, end)) = scan_clock(f, j)
    {
        let hours: u64 = num.int.parse().unwrap_or(99);
        if hours <= 24 {
            return (
                Kind::Time {
                    hours,
                    minutes,
                    seconds,
                },
                end,
            );
        }
    }
    if char_at(f, j) == Some('.') && is_digit(f.get(j + 1)) {
        let mut frac = String::new();
        j = scan_digits(f, j + 1, &mut frac);
        num.frac = Some(frac);
    }
    // Suffixes: ordinal letters, plural s.
    let mut k = j;
    while is_letter(f.get(k)) {
        k += 1;
    }
    let letters: String = f[j..k].iter().map(|c| c.c.to_ascii_lowercase()).collect();
    if num.frac.is_none() && !num.int.is_empty() && ["st", "nd", "rd", "th"].contains(&&*letters) {
        num.suffix = Suffix::Ordinal;
        j = k;
    } else if !num.int.is_empty() && letters == "s" {
        num.suffix = Suffix::Plural;
        j = k;
    } else if !num.int.is_empty()
        && k == j
        && char_at(f, j) == Some('\'')
        && matches!(char_at(f, j + 1), Some('s' | 'S'))
        && !is_letter(f.get(j + 2))
    {
        num.suffix = Suffix::Plural;
        j += 2;
    }
    (Kind::Number(num), j)
}

/// `:mm` or `:mm:ss` at `j`: minutes, seconds and the end.
fn scan_clock(f: &[FChar], j: usize) -> Option<(u64, Option<u64>, usize)> {
    let two = |at: usize| -> Option<u64> {
        (char_at(f, at) == Some(':')
            && is_digit(f.get(at + 1))
            && is_digit(f.get(at + 2))
            && !is_digit(f.get(at + 3)))
        .then(|| {
            let d = |k: usize| u64::from(f[k].c as u8 - b'0');
            d(at + 1) * 10 + d(at + 2)
        })
        .filter(|&v| v <= 59)
    };
    let minutes = two(j)?;
    match two(j + 3) {
        Some(seconds) => Some((minutes, Some(seconds), j + 6)),
        None => Some((minutes, None, j + 3)),
    }
}

fn scan_word(f: &[FChar], i: usize) -> (Kind, usize) {
    // Dotted single letters: U.S. e.g. a.m.
    if !is_letter(f.get(i + 1))
        && char_at(f, i + 1) == Some('.')
        && is_letter(f.get(i + 2))
        && !is_letter(f.get(i + 3))
    {
        let mut letters = Vec::new();
        let mut j = i;
        while is_letter(f.get(j)) && !is_letter(f.get(j + 1)) {
            letters.push(f[j]);
            j += 1;
            if char_at(f, j) == Some('.') {
                j += 1;
            } else {
                break;
            }
        }
        return (Kind::Dotted(letters), j);
    }
    let mut j = i;
    while is_letter(f.get(j)) {
        j += 1;
    }
    // Apostrophes inside a word: don't, o'clock, rock'n'roll.
    while char_at(f, j) == Some('\'') && is_letter(f.get(j + 1)) {
        j += 1;
        while is_letter(f.get(j)) {
            j += 1;
        }
    }
    // The possessive of a plural: dogs'.
    if char_at(f, j) == Some('\'')
        && matches!(char_at(f, j - 1), Some('s' | 'S'))
        && !is_letter(f.get(j + 1))
        && !is_digit(f.get(j + 1))
    {
        j += 1;
    }
    let word: String = f[i..j].iter().map(|c| c.c).collect();
    let lower = word.to_ascii_lowercase();
    if char_at(f, j) == Some('.') && PERIOD_ABBREVIATIONS.contains(&lower.as_str()) {
        return (Kind::Abbrev(word), j + 1);
    }
    (Kind::Word(word), j)
}

const ONES: [&str; 20] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
];
const TENS: [&str; 10] = [
    "", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety",
];
const SCALES: [&str; 5] = ["", "thousand", "million", "billion", "trillion"];
/// Integers of more digits than this are read digit by digit (below 10^15 they are read with
/// the scales up to "trillion").
const MAX_CARDINAL_DIGITS: usize = 15;

fn below_thousand(n: u64, out: &mut Vec<String>) {
    if n >= 100 {
        out.push(ONES[(n / 100) as usize].to_owned());
        out.push("hundred".to_owned());
    }
    let r = (n % 100) as usize;
    if r >= 20 {
        out.push(TENS[r / 10].to_owned());
        if r % 10 > 0 {
            out.push(ONES[r % 10].to_owned());
        }
    } else if r > 0 {
        out.push(ONES[r].to_owned());
    }
}

/// An integer below 10^15 in words, American style ("one hundred twenty three").
fn cardinal(n: u64, out: &mut Vec<String>) {
    if n == 0 {
        out.push("zero".to_owned());
        return;
    }
    let mut groups = [0u64; 6];
    let mut rest = n;
    for g in &mut groups {
        *g = rest % 1000;
        rest /= 1000;
    }
    for scale in (0..groups.len()).rev() {
        if groups[scale] > 0 {
            below_thousand(groups[scale], out);
            if scale > 0 {
                out.push(SCALES[scale.min(SCALES.len() - 1)].to_owned());
            }
        }
    }
}

fn digits(s: &str, out: &mut Vec<String>) {
    for c in s.bytes() {
        out.push(ONES[usize::from(c - b'0')].to_owned());
    }
}

/// A year: 1999 → nineteen ninety nine, 2024 → twenty twenty four, 1905 → nineteen oh five,
/// 1900 → nineteen hundred, 2000 → two thousand, 2007 → two thousand seven.
fn year(y: u64, out: &mut Vec<String>) {
    let (hi, lo) = (y / 100, y % 100);
    if (2000..2010).contains(&y) {
        cardinal(y, out);
    } else {
        cardinal(hi, out);
        match lo {
            0 => out.push("hundred".to_owned()),
            1..=9 => {
                out.push("oh".to_owned());
                cardinal(lo, out);
            }
            _ => cardinal(lo, out),
        }
    }
}

/// The ordinal of a cardinal's last word: one → first, twenty → twentieth, hundred → hundredth.
fn ordinal(word: &str) -> String {
    match word {
        "one" => "first".to_owned(),
        "two" => "second".to_owned(),
        "three" => "third".to_owned(),
        "five" => "fifth".to_owned(),
        "eight" => "eighth".to_owned(),
        "nine" => "ninth".to_owned(),
        "twelve" => "twelfth".to_owned(),
        w if w.ends_with('y') => format!("{}ieth", &w[..w.len() - 1]),
        w => format!("{w}th"),
    }
}

/// The plural of a number's last word: ninety → nineties, six → sixes, hundred → hundreds.
fn plural(word: &str) -> String {
    if let Some(stem) = word.strip_suffix('y') {
        format!("{stem}ies")
    } else if word.ends_with('x') || word.ends_with('s') {
        format!("{word}es")
    } else {
        format!("{word}s")
    }
}

/// The integer part of a number in words (digit by digit when it has a leading zero or is too
/// long for the scales).
fn integer_words(int: &str, grouped: bool, out: &mut Vec<String>) {
    if int.len() > MAX_CARDINAL_DIGITS || (int.len() > 1 && int.starts_with('0') && !grouped) {
        digits(int, out);
    } else {
        cardinal(int.parse().unwrap_or(0), out);
    }
}

/// The value of an integer part when it is read as a cardinal.
fn small_value(int: &str) -> Option<u64> {
    if int.len() <= MAX_CARDINAL_DIGITS {
        int.parse().ok()
    } else {
        None
    }
}

/// (singular, plural, sub-unit singular, sub-unit plural) of a currency.
fn currency_names(
    c: char,
) -> (
    &'static str,
    &'static str,
    Option<(&'static str, &'static str)>,
) {
    match c {
        '$' => ("dollar", "dollars", Some(("cent", "cents"))),
        '£' => ("pound", "pounds", Some(("penny", "pence"))),
        '€' => ("euro", "euros", Some(("cent", "cents"))),
        _ => ("yen", "yen", None),
    }
}

/// A plain number in words: sign, integer, decimals, suffix.
fn plain_number(num: &Num, out: &mut Vec<String>) {
    if num.negative {
        out.push("minus".to_owned());
    }
    let is_year = !num.grouped
        && num.frac.is_none()
        && num.currency.is_none()
        && !num.negative
        && num.suffix != Suffix::Ordinal
        && num.int.len() == 4
        && small_value(&num.int).is_some_and(|y| (1100..2100).contains(&y));
    let first = out.len();
    if is_year {
        year(small_value(&num.int).unwrap_or(0), out);
    } else if !num.int.is_empty() {
        integer_words(&num.int, num.grouped, out);
    }
    if let Some(frac) = &num.frac {
        out.push("point".to_owned());
        digits(frac, out);
    }
    if out.len() > first
        && let Some(last) = out.last_mut()
    {
        match num.suffix {
            Suffix::None => {}
            Suffix::Ordinal => *last = ordinal(last),
            Suffix::Plural => *last = plural(last),
        }
    }
}

/// Whether the number is exactly one (for "one dollar", "one kilogram").
fn is_one(num: &Num) -> bool {
    num.int == "1" && num.frac.is_none()
}

/// A sum of money: $5.50 → five dollars and fifty cents; $0.99 → ninety nine cents;
/// $2.5 → two point five dollars; with `scale` ("million") → five million dollars.
fn money(num: &Num, currency: char, scale: Option<&str>, out: &mut Vec<String>) {
    let (one, many, sub) = currency_names(currency);
    let plain = Num {
        currency: None,
        ..num.clone()
    };
    if let Some(scale) = scale {
        plain_number(&plain, out);
        out.push(scale.to_owned());
        out.push(many.to_owned());
        return;
    }
    let cents = match (&num.frac, sub) {
        (Some(f), Some(_)) if f.len() == 2 => f.parse::<u64>().ok(),
        _ => None,
    };
    match (cents, sub, small_value(&num.int)) {
        (Some(cents), Some((sub_one, sub_many)), units) => {
            if num.negative {
                out.push("minus".to_owned());
            }
            let units = units.unwrap_or(0);
            if units > 0 || cents == 0 || num.int.len() > MAX_CARDINAL_DIGITS {
                integer_words(if num.int.is_empty() { "0" } else { &num.int }, true, out);
                out.push(if units == 1 { one } else { many }.to_owned());
                if cents > 0 {
                    out.push("and".to_owned());
                }
            }
            if cents > 0 {
                cardinal(cents, out);
                out.push(if cents == 1 { sub_one } else { sub_many }.to_owned());
            }
        }
        _ => {
            plain_number(&plain, out);
            out.push(if is_one(num) { one } else { many }.to_owned());
        }
    }
}

fn clock(
    hours: u64,
    minutes: u64,
    seconds: Option<u64>,
    before_am_pm: bool,
    out: &mut Vec<String>,
) {
    cardinal(hours, out);
    match minutes {
        0 if before_am_pm || seconds.is_some() => {}
        0 => out.push("o'clock".to_owned()),
        1..=9 => {
            out.push("oh".to_owned());
            cardinal(minutes, out);
        }
        _ => cardinal(minutes, out),
    }
    if let Some(s) = seconds {
        out.push("and".to_owned());
        cardinal(s, out);
        out.push(if s == 1 { "second" } else { "seconds" }.to_owned());
    }
}

/// Reads `text` out as words. `known(word)` says whether the pronouncing dictionary has a word
/// (lower case), which decides whether an all-capitals word is read as a word or spelled.
pub(crate) fn normalize(text: &str, known: &dyn Fn(&str) -> bool) -> Normalized {
    let folded = fold(text);
    let toks = scan(&folded);
    let mut r = Reader {
        text,
        known,
        out: Normalized::default(),
    };
    r.read(&toks);
    r.out
}

struct Reader<'a> {
    text: &'a str,
    known: &'a dyn Fn(&str) -> bool,
    out: Normalized,
}

fn adjacent(toks: &[Tok], k: usize) -> Option<&Tok> {
    toks.get(k).filter(|t| !t.space_before)
}

fn is_am_pm(t: Option<&Tok>) -> bool {
    match t.map(|t| &t.kind) {
        Some(Kind::Word(w)) => matches!(w.to_ascii_lowercase().as_str(), "am" | "pm"),
        Some(Kind::Dotted(l)) => {
            l.len() == 2 && matches!(l[0].c, 'a' | 'A' | 'p' | 'P') && matches!(l[1].c, 'm' | 'M')
        }
        _ => false,
    }
}

fn is_capitalized(t: Option<&Tok>) -> bool {
    match t.map(|t| &t.kind) {
        Some(Kind::Word(w) | Kind::Abbrev(w)) => w.starts_with(|c: char| c.is_ascii_uppercase()),
        _ => false,
    }
}

impl Reader<'_> {
    fn emit(&mut self, text: &str, span: Range<usize>, letter: bool) {
        self.out.words.push(Spoken {
            text: text.to_ascii_lowercase(),
            span,
            letter,
        });
    }

    fn emit_all<S: AsRef<str>>(&mut self, words: &[S], span: Range<usize>) {
        for w in words {
            self.emit(w.as_ref(), span.clone(), false);
        }
    }

    /// Spells `word` (ASCII letters) as letter names; each letter gets its own byte when the
    /// input has the word as written, else all of them the word's span (é → e, ß → ss).
    fn spell(&mut self, word: &str, span: Range<usize>) {
        let exact = self.text.get(span.clone()) == Some(word);
        for (i, c) in word.char_indices() {
            let at = if exact {
                span.start + i..span.start + i + 1
            } else {
                span.clone()
            };
            self.emit(&c.to_string(), at, true);
        }
    }

    fn note(&mut self, t: &Tok, why: &str) {
        let what = &self.text[t.start..t.end];
        self.out.notes.push(format!(
            "skipped {what:?} at bytes {}..{}: {why}",
            t.start, t.end
        ));
    }

    fn read(&mut self, toks: &[Tok]) {
        // Sentence start: at the start and after . ! ? (for "St." and "Dr." readings).
        let mut sentence_start = true;
        // The word before was a capitalised name (not opening a sentence) or a number.
        let mut after_name_or_number = false;
        let mut k = 0;
        while k < toks.len() {
            let t = &toks[k];
            let span = t.start..t.end;
            let mut name_or_number = false;
            let mut skip = 0;
            match &t.kind {
                Kind::Word(w) => {
                    let lower = w.to_ascii_lowercase();
                    let prev = k.checked_sub(1).map(|p| &toks[p].kind);
                    let after_number = matches!(prev, Some(Kind::Number(n)) if n.suffix == Suffix::None && n.currency.is_none())
                        || matches!(prev, Some(Kind::Time { .. }));
                    if after_number && matches!(lower.as_str(), "am" | "pm") {
                        self.spell(w, span);
                    } else if let Some((_, one, many)) = UNITS
                        .iter()
                        .find(|u| u.0 == lower)
                        .filter(|_| matches!(prev, Some(Kind::Number(n)) if n.suffix == Suffix::None && n.currency.is_none()))
                    {
                        let single = matches!(prev, Some(Kind::Number(n)) if is_one(n));
                        self.emit_all(if single { one } else { many }, span);
                    } else if is_word_abbreviation(w) {
                        self.abbreviation(w, &lower, span, toks, k, after_name_or_number);
                    } else {
                        name_or_number = !sentence_start && is_capitalized(Some(t));
                        self.word(w, &lower, span);
                    }
                }
                Kind::Abbrev(w) => {
                    let lower = w.to_ascii_lowercase();
                    if lower == "no" || lower == "nos" {
                        let numbered =
                            matches!(toks.get(k + 1).map(|t| &t.kind), Some(Kind::Number(_)));
                        if numbered {
                            self.emit(
                                if lower == "no" { "number" } else { "numbers" },
                                span,
                                false,
                            );
                        } else {
                            self.word(w, &lower, span);
                        }
                    } else {
                        self.abbreviation(w, &lower, span, toks, k, after_name_or_number);
                    }
                }
                Kind::Dotted(letters) => {
                    let key: String = letters
                        .iter()
                        .map(|l| l.c.to_ascii_lowercase())
                        .flat_map(|c| [c, '.'])
                        .collect();
                    if let Some(words) = dotted_words(&key) {
                        self.emit_all(words, span);
                    } else {
                        for l in letters {
                            self.emit(&l.c.to_string(), l.start..l.end, true);
                        }
                    }
                }
                Kind::Number(num) => {
                    name_or_number = true;
                    skip = self.number(num, span, toks, k);
                }
                Kind::Time {
                    hours,
                    minutes,
                    seconds,
                } => {
                    let mut words = Vec::new();
                    clock(
                        *hours,
                        *minutes,
                        *seconds,
                        is_am_pm(toks.get(k + 1)),
                        &mut words,
                    );
                    self.emit_all(&words, span);
                }
                Kind::Sym(c) => {
                    skip = self.symbol(*c, t, toks, k);
                }
                Kind::Skipped { foreign } => self.note(
                    t,
                    if *foreign {
                        "not Latin letters"
                    } else {
                        "no reading for this symbol"
                    },
                ),
            }
            match &t.kind {
                Kind::Sym('.' | '!' | '?') => sentence_start = true,
                Kind::Sym(_) | Kind::Skipped { .. } => {}
                _ => sentence_start = false,
            }
            if !matches!(t.kind, Kind::Sym(_)) {
                after_name_or_number = name_or_number;
            }
            k += 1 + skip;
        }
    }

    /// An ordinary word: from the dictionary, else spelled when it looks like an acronym
    /// (capitals, or no vowel letter), else as written (for the letter-to-sound rules).
    fn word(&mut self, w: &str, lower: &str, span: Range<usize>) {
        if (self.known)(lower) {
            self.emit(lower, span, false);
            return;
        }
        let letters: String = w.chars().filter(char::is_ascii_alphabetic).collect();
        // "CDs", "CD's": the capitals spelled, the last letter with the plural.
        let caps_plural = letters.len() >= 3
            && letters.ends_with('s')
            && letters[..letters.len() - 1]
                .chars()
                .all(|c| c.is_ascii_uppercase());
        let all_caps = letters.len() >= 2 && letters.chars().all(|c| c.is_ascii_uppercase());
        let no_vowel = letters.len() >= 2
            && !letters
                .chars()
                .any(|c| matches!(c.to_ascii_lowercase(), 'a' | 'e' | 'i' | 'o' | 'u' | 'y'));
        if caps_plural {
            let stem_len = w.trim_end_matches(['s', '\'']).len();
            let exact = self.text.get(span.clone()) == Some(w);
            let (head, tail) = if exact {
                let cut = span.start + stem_len - 1;
                (span.start..cut, cut..span.end)
            } else {
                (span.clone(), span.clone())
            };
            self.spell(&w[..stem_len - 1], head);
            let last = w[stem_len - 1..stem_len].to_ascii_lowercase();
            self.emit(&format!("{last}'s"), tail, true);
        } else if (all_caps || no_vowel) && !w.contains('\'') {
            self.spell(w, span);
        } else {
            self.emit(lower, span, false);
        }
    }

    /// Mr Dr St vs etc with or without their period.
    fn abbreviation(
        &mut self,
        w: &str,
        lower: &str,
        span: Range<usize>,
        toks: &[Tok],
        k: usize,
        after_name_or_number: bool,
    ) {
        // "Dr." and "St." after a name or a number are the street's ("Baker St.", "221 Main
        // Dr."), else the title's ("Dr. Smith", "St. Louis").
        let place = after_name_or_number || !is_capitalized(toks.get(k + 1));
        let words: &[&str] = match lower {
            "dr" if place && after_name_or_number => &["drive"],
            "dr" => &["doctor"],
            "st" if place => &["street"],
            "st" => &["saint"],
            _ => abbreviation_words(lower).unwrap_or(&[]),
        };
        if words.is_empty() {
            self.word(w, lower, span);
        } else {
            self.emit_all(words, span);
        }
    }

    /// A number and what it takes with it (a currency sign after it, a scale word after a sum
    /// of money); returns how many tokens after it it used.
    fn number(&mut self, num: &Num, span: Range<usize>, toks: &[Tok], k: usize) -> usize {
        let mut words = Vec::new();
        if let Some(used) = self.fraction(num, &span, toks, k) {
            return used;
        }
        let mut used = 0;
        let mut span = span;
        // 5€, 5$: the currency sign after the number.
        let mut currency = num.currency;
        if currency.is_none()
            && let Some(t) = adjacent(toks, k + 1)
            && let Kind::Sym(c @ ('$' | '£' | '€' | '¥')) = t.kind
        {
            currency = Some(c);
            used = 1;
            span.end = t.end;
        }
        match currency {
            Some(c) => {
                let scale = match toks.get(k + 1 + used).map(|t| &t.kind) {
                    Some(Kind::Word(w)) => {
                        let lower = w.to_ascii_lowercase();
                        SCALES[1..].iter().find(|s| **s == lower).copied()
                    }
                    _ => None,
                };
                if let Some(scale) = scale {
                    used += 1;
                    span.end = toks[k + used].end;
                    money(num, c, Some(scale), &mut words);
                } else {
                    money(num, c, None, &mut words);
                }
            }
            None => plain_number(num, &mut words),
        }
        // "5¢": cents.
        if let Some(t) = adjacent(toks, k + 1 + used)
            && t.kind == Kind::Sym('¢')
        {
            words.push(if is_one(num) { "cent" } else { "cents" }.to_owned());
            used += 1;
            span.end = t.end;
        }
        self.emit_all(&words, span);
        used
    }

    /// A simple fraction, 1/2 3/4 5/8 (denominators 2 to 10, not part of a date such as
    /// 12/25/2024): one half, three quarters, five eighths; returns the tokens it used.
    fn fraction(
        &mut self,
        num: &Num,
        span: &Range<usize>,
        toks: &[Tok],
        k: usize,
    ) -> Option<usize> {
        let plain = |n: &Num| {
            n.frac.is_none()
                && !n.grouped
                && n.currency.is_none()
                && n.suffix == Suffix::None
                && !n.int.is_empty()
                && n.int.len() <= 3
        };
        let slash = |t: Option<&Tok>| t.is_some_and(|t| t.kind == Kind::Sym('/'));
        let before = k.checked_sub(1).map(|p| &toks[p]);
        if !plain(num) || (slash(before) && !toks[k].space_before) {
            return None;
        }
        let Kind::Number(den) = &adjacent(toks, k + 2)?.kind else {
            return None;
        };
        if !slash(adjacent(toks, k + 1)) || !plain(den) || slash(adjacent(toks, k + 3)) {
            return None;
        }
        let numerator: u64 = num.int.parse().ok()?;
        let denominator: u64 = den.int.parse().ok()?;
        if !(2..=10).contains(&denominator) || den.negative {
            return None;
        }
        let mut words = Vec::new();
        plain_number(num, &mut words);
        let one = numerator == 1;
        let name = match denominator {
            2 => if one { "half" } else { "halves" }.to_owned(),
            4 => if one { "quarter" } else { "quarters" }.to_owned(),
            d => {
                let o = ordinal(ONES[d as usize]);
                if one { o } else { format!("{o}s") }
            }
        };
        words.push(name);
        self.emit_all(&words, span.start..toks[k + 2].end);
        Some(2)
    }

    /// A symbol read as words, skipped in silence (punctuation), or skipped with a note;
    /// returns how many tokens after it it used.
    fn symbol(&mut self, c: char, t: &Tok, toks: &[Tok], k: usize) -> usize {
        let span = t.start..t.end;
        let next_number = matches!(
            adjacent(toks, k + 1).map(|t| &t.kind),
            Some(Kind::Number(_))
        );
        let words: &[&str] = match c {
            '&' => &["and"],
            '+' => &["plus"],
            '@' => &["at"],
            '=' => &["equals"],
            '%' => &["percent"],
            '$' => &["dollars"],
            '£' => &["pounds"],
            '€' => &["euros"],
            '¥' => &["yen"],
            '¢' => &["cents"],
            '°' => &["degrees"],
            '×' => &["times"],
            '÷' => &["divided", "by"],
            '±' => &["plus", "or", "minus"],
            '½' | '¼' | '¾' => {
                let after_number = !t.space_before
                    && matches!(
                        k.checked_sub(1).map(|p| &toks[p].kind),
                        Some(Kind::Number(_))
                    );
                match (c, after_number) {
                    ('½', true) => &["and", "a", "half"],
                    ('½', false) => &["one", "half"],
                    ('¼', true) => &["and", "a", "quarter"],
                    ('¼', false) => &["one", "quarter"],
                    (_, true) => &["and", "three", "quarters"],
                    (_, false) => &["three", "quarters"],
                }
            }
            '#' if next_number => &["number"],
            '\'' => return self.apostrophe(t, toks, k),
            '.' | ',' | ';' | ':' | '!' | '?' | '"' | '(' | ')' | '[' | ']' | '{' | '}' | '-'
            | '_' | '/' | '*' | '~' | '`' | '#' => &[],
            _ => {
                self.note(t, "no reading for this symbol");
                &[]
            }
        };
        self.emit_all(words, span);
        0
    }

    /// A leading apostrophe: 'cause, 'em (when the dictionary has them), rock 'n' roll.
    fn apostrophe(&mut self, t: &Tok, toks: &[Tok], k: usize) -> usize {
        let Some(next) = adjacent(toks, k + 1) else {
            return 0;
        };
        let Kind::Word(w) = &next.kind else {
            return 0;
        };
        let lower = w.to_ascii_lowercase();
        if lower == "n" && adjacent(toks, k + 2).is_some_and(|t| t.kind == Kind::Sym('\'')) {
            self.emit("and", t.start..toks[k + 2].end, false);
            return 2;
        }
        let with = format!("'{lower}");
        if t.space_before && (self.known)(&with) {
            self.emit(&with, t.start..next.end, false);
            return 1;
        }
        0
    }
}

/// Mr Mrs Ms Dr St Jr Sr written without a period (capitalised), vs and etc in any case.
fn is_word_abbreviation(w: &str) -> bool {
    matches!(
        w,
        "Mr" | "Mrs" | "Ms" | "Dr" | "St" | "Jr" | "Sr" | "MR" | "MRS" | "DR" | "ST" | "JR" | "SR"
    ) || matches!(w.to_ascii_lowercase().as_str(), "vs" | "etc")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small stand-in dictionary, so these tests read the normaliser alone.
    fn known(w: &str) -> bool {
        [
            "don't",
            "i'm",
            "we've",
            "o'clock",
            "rock'n'roll",
            "'cause",
            "john's",
            "us",
            "it",
            "fbi",
            "hello",
            "world",
            "well",
            "known",
            "cafe",
            "naive",
            "strasse",
            "encyclopaedia",
            "a",
            "i",
            "read",
            "the",
            "smith",
            "paid",
            "on",
        ]
        .contains(&w)
            || w.chars().all(|c| c.is_ascii_lowercase()) && w.len() > 3 && !w.contains("xk")
    }

    fn words(text: &str) -> Vec<String> {
        normalize(text, &known)
            .words
            .into_iter()
            .map(|w| {
                if w.letter {
                    format!("<{}>", w.text)
                } else {
                    w.text
                }
            })
            .collect()
    }

    fn says(text: &str, expected: &str) {
        assert_eq!(words(text).join(" "), expected, "{text:?}");
    }

    #[test]
    fn the_briefs_example() {
        says(
            "Dr. Smith paid $5.50 on the 3rd",
            "doctor smith paid five dollars and fifty cents on the third",
        );
    }

    #[test]
    fn case_punctuation_and_hyphens() {
        says("Hello, WORLD!", "hello world");
        says("well-known", "well known");
        says("\"(Hello)\" ... [world]; {well}", "hello world well");
        says("", "");
        says("  \t\n ", "");
    }

    #[test]
    fn apostrophes_contractions_and_possessives() {
        says(
            "Don't, I'm sure we've got rock'n'roll at 7 o'clock",
            "don't i'm sure we've got rock'n'roll at seven o'clock",
        );
        says("John's dogs' 'cause", "john's dogs' 'cause");
        says("rock 'n' roll", "rock and roll");
        // Curly apostrophes and quotes are the straight ones.
        says("Don\u{2019}t \u{201c}hello\u{201d}", "don't hello");
        says("'hello'", "hello");
    }

    #[test]
    fn letters_outside_ascii_are_folded() {
        says("Café naïve Straße", "cafe naive strasse");
        says("encyclopædia", "encyclopaedia");
        // Decomposed é (e + combining acute), full-width letters and punctuation, a ligature.
        says("cafe\u{301}", "cafe");
        says("\u{ff28}\u{ff45}\u{ff4c}\u{ff4c}\u{ff4f}\u{ff01}", "hello");
        says("\u{fb01}nal", "final");
        // Dashes and the minus sign.
        says("well\u{2014}known \u{2212}5", "well known minus five");
    }

    #[test]
    fn cardinals_negatives_decimals_and_separators() {
        says(
            "0 7 13 20 21 100 101 999",
            "zero seven thirteen twenty twenty one one hundred one hundred one nine hundred ninety nine",
        );
        says("1,000", "one thousand");
        says(
            "1,234,567",
            "one million two hundred thirty four thousand five hundred sixty seven",
        );
        says(
            "999,999,999,999,999",
            "nine hundred ninety nine trillion nine hundred ninety nine billion nine hundred ninety nine million nine hundred ninety nine thousand nine hundred ninety nine",
        );
        says("1000000000000", "one trillion");
        says("-5", "minus five");
        says("3.14", "three point one four");
        says(".5", "point five");
        says("-0.25", "minus zero point two five");
        says("10-20", "ten twenty");
        says("007", "zero zero seven");
        // Past the scales: digit by digit.
        says(
            "12345678901234567",
            "one two three four five six seven eight nine zero one two three four five six seven",
        );
        // "1,00" is not a thousands group: one, zero zero.
        says("1,00", "one zero zero");
    }

    #[test]
    fn ordinals_years_and_plurals() {
        says(
            "1st 2nd 3rd 4th 11th 12th 22nd 103rd",
            "first second third fourth eleventh twelfth twenty second one hundred third",
        );
        says(
            "20th 100th 1000000th",
            "twentieth one hundredth one millionth",
        );
        says("1999", "nineteen ninety nine");
        says("2024", "twenty twenty four");
        says(
            "2000 2007 1900 1905 2010",
            "two thousand two thousand seven nineteen hundred nineteen oh five twenty ten",
        );
        says(
            "1990s 80s 1800's",
            "nineteen nineties eighties eighteen hundreds",
        );
        // Four digits outside the years, and grouped: cardinals.
        says(
            "1000 2100 1,999",
            "one thousand two thousand one hundred one thousand nine hundred ninety nine",
        );
    }

    #[test]
    fn times_money_and_percentages() {
        says("7:30", "seven thirty");
        says(
            "7:05 7:00 12:30:15",
            "seven oh five seven o'clock twelve thirty and fifteen seconds",
        );
        says(
            "7:00 pm 9am 10:15 a.m.",
            "seven <p> <m> nine <a> <m> ten fifteen <a> <m>",
        );
        says("25:00", "twenty five zero zero");
        says("$5.50", "five dollars and fifty cents");
        says(
            "$1 $1.01 $0.99 $0.00",
            "one dollar one dollar and one cent ninety nine cents zero dollars",
        );
        says(
            "$2.5 $1,000,000",
            "two point five dollars one million dollars",
        );
        says("$5 million", "five million dollars");
        says(
            "£3.20 €1 5€ ¥100 -$5",
            "three pounds and twenty pence one euro five euros one hundred yen minus five dollars",
        );
        says("50% 3.5 %", "fifty percent three point five percent");
        says("99¢", "ninety nine cents");
    }

    #[test]
    fn simple_fractions_but_not_dates() {
        says(
            "1/2 3/4 2/3 5/8 1/10",
            "one half three quarters two thirds five eighths one tenth",
        );
        says("-1/2", "minus one half");
        // Dates and other slashes: the numbers alone.
        says("12/25/2024", "twelve twenty five twenty twenty four");
        says("3/12 and/or", "three twelve and or");
    }

    #[test]
    fn abbreviations() {
        says("Mr. and Mrs. Smith", "mister and missus smith");
        says(
            "Dr. Smith lives on Oak Dr. near St. Louis",
            "doctor smith lives on oak drive near saint louis",
        );
        says(
            "Baker St. is near 5th St.",
            "baker street is near fifth street",
        );
        says(
            "e.g. this, i.e. that, etc.",
            "for example this that is that et cetera",
        );
        says(
            "Smith vs. Jones vs Brown",
            "smith versus jones versus brown",
        );
        says("No. 5 and no. more", "number five and no more");
        says("Mr Smith", "mister smith");
        says("Jan. 5", "january five");
    }

    #[test]
    fn acronyms_are_spelled_when_the_dictionary_lacks_them() {
        says("U.S. FBI XKCD", "<u> <s> fbi <x> <k> <c> <d>");
        says("US IT", "us it");
        says("CDs and DVD's", "<c> <d's> and <d> <v> <d's>");
        // A lower-case word with no vowel letter is spelled too.
        says("xkcd", "<x> <k> <c> <d>");
    }

    #[test]
    fn symbols_are_read_or_skipped_with_a_note() {
        says(
            "rock & roll + 2 = 4 @ home",
            "rock and roll plus two equals four at home",
        );
        says("#1 2½ 20°", "number one two and a half twenty degrees");
        let n = normalize("hello \u{1f600}\u{fe0f} world שלום < Привет", &known);
        let got: Vec<&str> = n.words.iter().map(|w| w.text.as_str()).collect();
        assert_eq!(got, ["hello", "world"]);
        assert_eq!(
            n.notes,
            [
                "skipped \"\u{1f600}\\u{fe0f}\" at bytes 6..13: no reading for this symbol",
                "skipped \"שלום\" at bytes 20..28: not Latin letters",
                "skipped \"<\" at bytes 29..30: no reading for this symbol",
                "skipped \"Привет\" at bytes 31..43: not Latin letters",
            ]
        );
    }

    #[test]
    fn every_word_keeps_the_span_it_came_from() {
        let text = "Café, well-known: $5 U.S. Straße";
        let n = normalize(text, &known);
        let spans: Vec<(&str, &str)> = n
            .words
            .iter()
            .map(|w| (w.text.as_str(), &text[w.span.clone()]))
            .collect();
        assert_eq!(
            spans,
            [
                ("cafe", "Café"),
                ("well", "well"),
                ("known", "known"),
                ("five", "$5"),
                ("dollars", "$5"),
                ("u", "U"),
                ("s", "S"),
                ("strasse", "Straße"),
            ]
        );
        // A combining mark belongs to the word before it.
        let text = "cafe\u{301} ok";
        let n = normalize(text, &known);
        assert_eq!(&text[n.words[0].span.clone()], "cafe\u{301}");
    }

    #[test]
    fn number_words_for_every_value_below_a_thousand_read_back() {
        // Reads the words back to the value: catches a missing or doubled word anywhere.
        fn value(words: &[String]) -> u64 {
            let mut total = 0;
            for w in words {
                if w == "hundred" {
                    total *= 100;
                } else if let Some(v) = ONES.iter().position(|o| o == w) {
                    total += v as u64;
                } else if let Some(v) = TENS.iter().position(|t| !t.is_empty() && t == w) {
                    total += 10 * v as u64;
                } else {
                    panic!("{w}");
                }
            }
            total
        }
        for n in 1..1000 {
            let mut words = Vec::new();
            cardinal(n, &mut words);
            assert_eq!(value(&words), n, "{words:?}");
        }
    }
}
