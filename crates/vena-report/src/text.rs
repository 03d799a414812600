//! Text as a person reads it: numbers ([`Num`]) and strings safe to show ([`shown`]), for the
//! CLI's output, the figures and the console alike.

/// A number as a person reads it, the one number formatter of the CLI's and the
/// console's text (summaries, tables, CSV, headings, figure labels). `{}` rounds to six significant digits and drops
/// trailing zeros (`29.999999999999996` prints `30`, `89.9` prints `89.9`), in exponent form
/// outside 1e-4..1e6 (`1e308`); `{:.N}` prints N decimals. Neither ever prints `-0` (`-0.00`
/// prints `0.00`); past 1e15 `{:.N}` too is the exponent form. Width, alignment and `+` work
/// as for `f64`. The digits come from `vena_store::significant`, the one rule of every output;
/// records (JSON, CSV, the store) keep 12 of them (`vena_store::numbers`).
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

/// Shorthand for [`Num`].
pub fn num(x: f64) -> Num {
    Num(x)
}

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        let mut s = match f.precision() {
            // Decimals of a number past 1e15 are not digits anyone measured (`{:.2}` of
            // 1e308 would be 311 characters): the exponent form.
            Some(_) if x.is_finite() && x.abs() >= 1e15 => vena_store::significant(x, 6),
            Some(digits) => format!("{x:.digits$}"),
            // The one rule of every output (`vena_store::numbers`), to 6 digits for a person.
            None => vena_store::significant(x, 6),
        };
        if s.starts_with('-') && s[1..].bytes().all(|b| b == b'0' || b == b'.') {
            s.remove(0);
        }
        if f.sign_plus() && !s.starts_with('-') {
            s.insert(0, '+');
        }
        match (f.width(), f.align()) {
            (Some(w), Some(std::fmt::Alignment::Left)) => write!(f, "{s:<w$}"),
            (Some(w), Some(std::fmt::Alignment::Center)) => write!(f, "{s:^w$}"),
            (Some(w), _) => write!(f, "{s:>w$}"),
            (None, _) => f.write_str(&s),
        }
    }
}

/// `text` safe to show on a terminal, in SVG and in HTML: control characters (ESC, BEL, ...)
/// and the bidirectional overrides (which reorder what a terminal shows) are written as
/// escapes (`\u{1b}`); everything else is kept (XML's `<`, `&` are escaped where written).
pub fn shown(text: &str) -> std::borrow::Cow<'_, str> {
    let unsafe_char = |c: char| {
        c.is_control()
            || matches!(c, '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
    };
    if !text.chars().any(unsafe_char) {
        return text.into();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if unsafe_char(c) {
            out.push_str(&format!("\\u{{{:x}}}", u32::from(c)));
        } else {
            out.push(c);
        }
    }
    out.into()
}

#[cfg(test)]
mod tests {
    use super::{num, shown};

    #[test]
    fn shown_escapes_control_and_bidi_characters() {
        assert_eq!(shown("rabbit 7"), "rabbit 7");
        assert_eq!(shown("a\u{1b}[31mb\u{7}"), "a\\u{1b}[31mb\\u{7}");
        assert_eq!(shown("x\u{202e}y\n"), "x\\u{202e}y\\u{a}");
    }

    #[test]
    fn numbers_as_a_person_reads_them() {
        assert_eq!(num(29.999999999999996).to_string(), "30");
        assert_eq!(num(89.9).to_string(), "89.9");
        assert_eq!(num(89.9f64.to_radians().to_degrees()).to_string(), "89.9");
        assert_eq!(num(0.5).to_string(), "0.5");
        assert_eq!(num(1000.0).to_string(), "1000");
        assert_eq!(num(-0.0).to_string(), "0");
        assert_eq!(num(2.345_678_9).to_string(), "2.34568");
        assert_eq!(num(1e308).to_string(), "1e308");
        assert_eq!(num(-2.5e-7).to_string(), "-2.5e-7");
        assert_eq!(num(999_999.95).to_string(), "1e6");
        assert_eq!(num(f64::INFINITY).to_string(), "inf");
        assert_eq!(format!("{:.2}", num(-0.001)), "0.00");
        assert_eq!(format!("{:.2}", num(-0.006)), "-0.01");
        assert_eq!(format!("{:>6.1}", num(-0.04)), "   0.0");
        assert_eq!(format!("{:>+6.1}", num(-0.04)), "  +0.0");
        assert_eq!(format!("{:>+6.1}", num(2.0)), "  +2.0");
        assert_eq!(format!("{:<5}|", num(1.5)), "1.5  |");
        assert_eq!(format!("{:.0}", num(89.9)), "90");
    }
}
