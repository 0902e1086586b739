//! Markdown pieces shared by the commands' reports (`reproduce`'s report.md, `calibrate`'s).

/// The head of a Markdown table: `| c₁ | c₂ | … |` and the separator row `|---|---|…|`, each
/// ending in a newline.
pub fn table_head(columns: &[&str]) -> String {
    format!(
        "| {} |\n|{}\n",
        columns.join(" | "),
        "---|".repeat(columns.len())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The separator has one cell per column, so a renderer reads every column.
    #[test]
    fn the_separator_has_a_cell_per_column() {
        assert_eq!(table_head(&["a", "b [m]"]), "| a | b [m] |\n|---|---|\n");
        assert_eq!(table_head(&["x"]), "| x |\n|---|\n");
    }
}
