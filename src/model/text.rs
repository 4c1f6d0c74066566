//! Text shared by every phase's messages: short numbers and the closest
//! candidate of a did-you-mean ([`crate::diagnostic::Diagnostic::did_you_mean`]).

/// Joint angles \[rad\] as degrees to 0.01° for a message: `(0°, -60°, 100°)`.
pub fn fmt_degrees(q: &[f64]) -> String {
    let parts: Vec<String> = q
        .iter()
        .map(|x| {
            let d = (x.to_degrees() * 100.0).round() / 100.0;
            format!("{}°", fmt_num(if d == 0.0 { 0.0 } else { d }))
        })
        .collect();
    format!("({})", parts.join(", "))
}

/// A short number for messages: up to 4 significant digits.
pub fn fmt_num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.3e}");
    }
    // 4 significant digits, trailing zeros dropped
    let digits = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `s` padded with spaces to `width` terminal columns (a CJK character
/// takes two, a combining accent none): tables align on what a terminal
/// shows, not on characters.
pub fn pad(s: &str, width: usize) -> String {
    let w = unicode_width::UnicodeWidthStr::width(s);
    format!("{s}{}", " ".repeat(width.saturating_sub(w)))
}

/// `s` with its control characters escaped (`\u{1b}`), newlines and tabs
/// kept: user text (a file name, a label, a string in a task) printed to a
/// terminal cannot move the cursor, recolour it or retitle the window.
pub fn escape_controls(s: &str) -> std::borrow::Cow<'_, str> {
    escape_controls_but(s, &['\n', '\t'])
}

/// `s` with every control character escaped except those in `keep`.
pub fn escape_controls_but<'s>(s: &'s str, keep: &[char]) -> std::borrow::Cow<'s, str> {
    let escaped = |c: char| c.is_control() && !keep.contains(&c);
    if !s.chars().any(escaped) {
        return std::borrow::Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if escaped(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// The closest candidate within a small edit distance.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| {
            (
                // the edit distance (strsim's Levenshtein, over chars)
                strsim::levenshtein(&word.to_ascii_lowercase(), &c.to_ascii_lowercase()),
                c,
            )
        })
        .filter(|(d, c)| *d <= 2.max(c.len() / 3) && *d < word.len().max(1))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pad_counts_terminal_columns() {
        assert_eq!(pad("押す", 6), "押す  ");
        assert_eq!(pad("e\u{301}", 3), "e\u{301}  ");
        assert_eq!(pad("plain", 3), "plain");
    }

    #[test]
    fn formats_numbers_briefly() {
        assert_eq!(fmt_num(0.005), "0.005");
        assert_eq!(fmt_num(12.3456), "12.35");
        assert_eq!(fmt_num(1e6), "1.000e6");
        assert_eq!(fmt_num(-20.0), "-20");
        assert_eq!(fmt_num(0.001234), "0.001234");
        assert_eq!(fmt_num(1027.0), "1027");
        assert_eq!(fmt_num(7.957747e-5), "7.958e-5");
    }

    #[test]
    fn suggestions_are_close_words() {
        assert_eq!(suggest("mas", ["mass", "inertia"]), Some("mass"));
        assert_eq!(suggest("zzzz", ["mass"]), None);
    }
}
