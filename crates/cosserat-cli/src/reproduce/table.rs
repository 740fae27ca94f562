//! A small table type rendered as Markdown, CSV and aligned terminal text.

/// A table of already formatted cells.
#[derive(Clone, Debug, Default)]
pub struct Table {
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows of cells (same length as the headers).
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these headers.
    pub fn new(headers: &[&str]) -> Self {
        Self {
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// GitHub-flavoured Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.headers.join(" | "));
        s += &format!("|{}\n", "---|".repeat(self.headers.len()));
        for r in &self.rows {
            s += &format!("| {} |\n", r.join(" | "));
        }
        s
    }

    /// CSV (cells containing commas or quotes are quoted).
    pub fn csv(&self) -> String {
        let quote = |c: &String| {
            if c.contains(',') || c.contains('"') {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        };
        let mut s = self.headers.iter().map(quote).collect::<Vec<_>>().join(",") + "\n";
        for r in &self.rows {
            s += &(r.iter().map(quote).collect::<Vec<_>>().join(",") + "\n");
        }
        s
    }

    /// Columns padded to equal width for the terminal.
    pub fn text(&self) -> String {
        let n = self.headers.len();
        let width = |i: usize| {
            std::iter::once(&self.headers[i])
                .chain(self.rows.iter().map(|r| &r[i]))
                .map(|c| c.chars().count())
                .max()
                .unwrap_or(0)
        };
        let widths: Vec<usize> = (0..n).map(width).collect();
        let line = |cells: &[String]| {
            cells
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:>w$}"))
                .collect::<Vec<_>>()
                .join("  ")
        };
        let mut s = line(&self.headers) + "\n";
        for r in &self.rows {
            s += &(line(r) + "\n");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_all_three_forms() {
        let mut t = Table::new(&["n", "h_max (mm)"]);
        t.row(vec!["2".into(), "86.60".into()]);
        t.row(vec!["4".into(), "58.78, ok".into()]);
        assert_eq!(
            t.markdown(),
            "| n | h_max (mm) |\n|---|---|\n| 2 | 86.60 |\n| 4 | 58.78, ok |\n"
        );
        assert_eq!(t.csv(), "n,h_max (mm)\n2,86.60\n4,\"58.78, ok\"\n");
        assert!(
            t.text()
                .lines()
                .all(|l| l.chars().count() == t.text().lines().next().unwrap().chars().count())
        );
    }
}
