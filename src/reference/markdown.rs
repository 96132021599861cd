//! Markdown tables for the pages.

/// `text` as one table cell: on one line, its `|` escaped, doc comments'
/// line breaks turned into spaces, `<` and `>` outside code written as
/// entities (so that `DIR/<stem>.png` is no HTML tag).
///
/// ```
/// use fibregrasp::reference::cell;
/// assert_eq!(cell("a | b\nc"), "a \\| b c");
/// assert_eq!(cell("DIR/<stem>.png, `<x>`"), "DIR/&lt;stem&gt;.png, `<x>`");
/// ```
pub fn cell(text: &str) -> String {
    let one_line = text.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut out = String::with_capacity(one_line.len());
    let mut in_code = false;
    for c in one_line.chars() {
        match c {
            '`' => {
                in_code = !in_code;
                out.push(c);
            }
            '|' => out.push_str("\\|"),
            '<' if !in_code => out.push_str("&lt;"),
            '>' if !in_code => out.push_str("&gt;"),
            _ => out.push(c),
        }
    }
    out
}

/// A table with `headers` and `rows` (each cell made one with [`cell`]),
/// ending with a blank line.
///
/// ```
/// use fibregrasp::reference::table;
/// let t = table(&["code", "when"], &[vec!["`a`".into(), "x | y".into()]]);
/// assert_eq!(t, "| code | when |\n| --- | --- |\n| `a` | x \\| y |\n\n");
/// ```
pub fn table(headers: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = format!("| {} |\n|", headers.join(" | "));
    for _ in headers {
        out.push_str(" --- |");
    }
    out.push('\n');
    for row in rows {
        let cells: Vec<String> = row.iter().map(|c| cell(c)).collect();
        out.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    out.push('\n');
    out
}
