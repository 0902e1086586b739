//! Text markup of chart labels: `_{…}` is a subscript (`"T_{f}"` draws T with a lowered,
//! smaller f); everything else is literal text (a lone `_` stays an underscore).

/// The SVG text of `s` (escaped) with each `_{…}` as a subscript `<tspan>`.
pub(crate) fn rich(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(k) = rest.find("_{") {
        let Some(end) = rest[k + 2..].find('}') else {
            break;
        };
        out.push_str(&super::esc(&rest[..k]));
        out.push_str(&format!(
            "<tspan baseline-shift=\"sub\" font-size=\"75%\">{}</tspan>",
            super::esc(&rest[k + 2..k + 2 + end])
        ));
        rest = &rest[k + 2 + end + 1..];
    }
    out.push_str(&super::esc(rest));
    out
}

/// `s` without markup (for widths and plain-text contexts): `"T_{f}"` → `"Tf"`.
pub(crate) fn plain(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(k) = rest.find("_{") {
        let Some(end) = rest[k + 2..].find('}') else {
            break;
        };
        out.push_str(&rest[..k]);
        out.push_str(&rest[k + 2..k + 2 + end]);
        rest = &rest[k + 2 + end + 1..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::{plain, rich};

    #[test]
    fn subscripts_become_tspans_and_plain_text_drops_them() {
        assert_eq!(plain("T_{f} = −0.6 °C"), "Tf = −0.6 °C");
        let r = rich("T_{f} < 0");
        assert!(r.starts_with("T<tspan baseline-shift=\"sub\""), "{r}");
        assert!(r.contains(">f</tspan> &lt; 0"), "{r}");
        assert_eq!(rich("a_b"), "a_b");
        assert_eq!(plain("w_{0"), "w_{0");
    }
}
