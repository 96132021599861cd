//! Stage positions for `fibregrasp calibrate`, from a file or typed: one
//! `x y` per line in stage µm (a comma may stand between them), `#` starts
//! a comment, blank lines are skipped. Errors name the file and the line.

use std::path::Path;

/// A position that cannot be read, or a file of too few.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PositionsError {
    /// The file cannot be read.
    #[error("{path}: {message}")]
    Read {
        /// The file.
        path: String,
        /// Why not.
        message: String,
    },
    /// A line that is not a position.
    #[error("{path}:{line}: {message}")]
    Line {
        /// The file.
        path: String,
        /// The line's number, from 1.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// Fewer than three positions, or all on one line.
    #[error("{path}: {message}")]
    Spread {
        /// The file.
        path: String,
        /// What is wrong with them.
        message: String,
    },
}

/// Reads one position, `x y` (µm); `Ok(None)` for a blank or comment line.
///
/// ```
/// use fibregrasp::calibration::positions::parse_line;
/// assert_eq!(parse_line(" 1500 -20.5  # right"), Ok(Some([1500.0, -20.5])));
/// assert_eq!(parse_line("-1.5e3, 0"), Ok(Some([-1500.0, 0.0])));
/// assert_eq!(parse_line("# only a comment"), Ok(None));
/// assert!(parse_line("1500").unwrap_err().contains("two numbers"));
/// ```
pub fn parse_line(line: &str) -> Result<Option<[f64; 2]>, String> {
    let text = line.split('#').next().unwrap_or("").trim();
    if text.is_empty() {
        return Ok(None);
    }
    let fields: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|f| !f.is_empty())
        .collect();
    if fields.len() != 2 {
        return Err(format!(
            "expected the stage position as two numbers `x y` in µm, got `{text}`"
        ));
    }
    let mut v = [0.0; 2];
    for (slot, f) in v.iter_mut().zip(&fields) {
        *slot = match f.parse::<f64>() {
            Ok(n) if n.is_finite() => n,
            Ok(_) => return Err(format!("`{f}` is not a finite number of µm")),
            Err(_) => return Err(format!("`{f}` is not a number (µm) in `{text}`")),
        };
    }
    Ok(Some(v))
}

/// Reads the positions of `text`; `origin` names it in errors. At least
/// three, not all on one line.
pub fn parse(text: &str, origin: &str) -> Result<Vec<[f64; 2]>, PositionsError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        match parse_line(line) {
            Ok(Some(p)) => out.push(p),
            Ok(None) => {}
            Err(message) => {
                return Err(PositionsError::Line {
                    path: origin.into(),
                    line: i + 1,
                    message,
                })
            }
        }
    }
    check_spread(&out).map_err(|message| PositionsError::Spread {
        path: origin.into(),
        message,
    })?;
    Ok(out)
}

/// Reads a positions file.
pub fn load(path: &Path) -> Result<Vec<[f64; 2]>, PositionsError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PositionsError::Read {
        path: origin.clone(),
        message: e.to_string(),
    })?;
    parse(&text, &origin)
}

/// Whether the positions can calibrate: three or more, not all on one line
/// (moves along one line tell nothing of the other direction).
///
/// ```
/// use fibregrasp::calibration::positions::check_spread;
/// assert!(check_spread(&[[0.0, 0.0], [1000.0, 0.0], [0.0, 1000.0]]).is_ok());
/// assert!(check_spread(&[[0.0, 0.0], [1000.0, 0.0], [-500.0, 0.0]]).unwrap_err().contains("line"));
/// ```
pub fn check_spread(positions: &[[f64; 2]]) -> Result<(), String> {
    if positions.len() < 3 {
        return Err(format!(
            "{} stage position(s): the fit needs at least three, not on one line",
            positions.len()
        ));
    }
    if !super::fit::spans_a_plane(positions) {
        return Err(
            "the stage positions lie on one line: moves along it tell nothing of the other \
             direction; add a position off the line"
                .into(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_of_positions_with_comments_and_blank_lines() {
        let text = "# a cross, ±1.5 mm\n0 0\n\n1500 0   # right\n-1500,0\n0 1500\n\t0 -1500\n";
        assert_eq!(
            parse(text, "cross.txt").unwrap(),
            [
                [0.0, 0.0],
                [1500.0, 0.0],
                [-1500.0, 0.0],
                [0.0, 1500.0],
                [0.0, -1500.0]
            ]
        );
    }

    #[test]
    fn errors_name_the_file_and_the_line() {
        let e = |text: &str| parse(text, "p.txt").unwrap_err().to_string();
        let msg = e("0 0\n1500 0\n# fine\n1500\n");
        assert!(msg.starts_with("p.txt:4: "), "{msg}");
        assert!(
            msg.contains("two numbers") && msg.contains("`1500`"),
            "{msg}"
        );
        let msg = e("0 0\n1 2 3\n");
        assert!(
            msg.starts_with("p.txt:2: ") && msg.contains("`1 2 3`"),
            "{msg}"
        );
        let msg = e("0 0\n1500 x\n");
        assert!(msg.starts_with("p.txt:2: ") && msg.contains("`x`"), "{msg}");
        let msg = e("0 0\ninf 0\n");
        assert!(
            msg.starts_with("p.txt:2: ") && msg.contains("finite"),
            "{msg}"
        );
        let msg = e("0 0\n1500 0\n");
        assert!(
            msg.starts_with("p.txt: ") && msg.contains("at least three"),
            "{msg}"
        );
        let msg = e("0 0\n1500 1500\n-700 -700\n");
        assert!(
            msg.starts_with("p.txt: ") && msg.contains("one line"),
            "{msg}"
        );
        let missing = load(Path::new("/nonexistent/positions.txt")).unwrap_err();
        assert!(
            missing
                .to_string()
                .starts_with("/nonexistent/positions.txt: "),
            "{missing}"
        );
    }
}
