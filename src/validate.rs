//! Checking configuration values: the error that names a bad key, and the
//! checks every section's `validate` is made of.
//!
//! Each section (`[analysis]`, `[tracking]`, `[server]`, `[source.gige]`, the
//! scene spec, ...) checks its own values with these and names the key
//! relative to its table; [`ParamError::under`] prefixes the table, so that
//! the configuration file names the key in full (`analysis.e_max_um`). The
//! messages are each caller's: a helper here that words its error itself
//! says so, and a caller that words the same check differently passes its
//! own message to [`check`].
//!
//! A numeric key's allowed values are a [`Range`] declared beside its
//! section: the check tests it ([`within`]) and the configuration
//! reference (`config::reference`) shows it, from the one declaration.

use std::net::{Ipv4Addr, SocketAddr};
use std::ops::RangeInclusive;

/// A parameter that is missing, malformed or out of range, named by its key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{key}`: {message}")]
pub struct ParamError {
    /// The TOML / JSON key, e.g. `e_max_um`.
    pub key: String,
    /// What is wrong with it.
    pub message: String,
}

impl ParamError {
    /// An error about `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        ParamError {
            key: key.into(),
            message: message.into(),
        }
    }

    /// The same error, its key named from the enclosing `table`.
    ///
    /// ```
    /// use fibregrasp::validate::ParamError;
    /// let e = ParamError::new("fps", "too fast").under("replay");
    /// assert_eq!(e, ParamError::new("replay.fps", "too fast"));
    /// ```
    pub fn under(self, table: &str) -> Self {
        ParamError::new(format!("{table}.{}", self.key), self.message)
    }
}

/// `Ok` when `ok`, otherwise an error about `key` with the message `message`
/// makes (only then).
///
/// ```
/// use fibregrasp::validate::check;
/// assert!(check(3 <= 64, "buffers", || unreachable!()).is_ok());
/// let e = check(false, "buffers", || "1 is outside 2..=64".into()).unwrap_err();
/// assert_eq!(e.to_string(), "parameter `buffers`: 1 is outside 2..=64");
/// ```
pub fn check(ok: bool, key: &str, message: impl FnOnce() -> String) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError::new(key, message()))
    }
}

/// Whether `v` is a finite number above zero.
///
/// ```
/// use fibregrasp::validate::is_positive;
/// assert!(is_positive(0.5));
/// assert!(!is_positive(0.0) && !is_positive(-1.0));
/// assert!(!is_positive(f64::NAN) && !is_positive(f64::INFINITY));
/// ```
pub fn is_positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Whether `v` is a finite number, zero or above.
///
/// ```
/// use fibregrasp::validate::is_non_negative;
/// assert!(is_non_negative(0.0) && is_non_negative(2.0));
/// assert!(!is_non_negative(-0.1) && !is_non_negative(f64::NAN));
/// ```
pub fn is_non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

/// Whether `v` is a finite number within `range` (both ends included).
///
/// ```
/// use fibregrasp::validate::finite_within;
/// assert!(finite_within(90.0, 90.0..=180.0) && finite_within(180.0, 90.0..=180.0));
/// assert!(!finite_within(200.0, 90.0..=180.0) && !finite_within(f64::NAN, 90.0..=180.0));
/// ```
pub fn finite_within(v: f64, range: RangeInclusive<f64>) -> bool {
    v.is_finite() && range.contains(&v)
}

/// Checks that `key`'s value `v` is a positive number ([`is_positive`]);
/// the error says "must be a positive number, got `v`".
///
/// ```
/// use fibregrasp::validate::positive;
/// assert!(positive("l_min_um", 1000.0).is_ok());
/// let e = positive("l_min_um", 0.0).unwrap_err();
/// assert_eq!(e.to_string(), "parameter `l_min_um`: must be a positive number, got 0");
/// ```
pub fn positive(key: &str, v: f64) -> Result<(), ParamError> {
    check(is_positive(v), key, || {
        format!("must be a positive number, got {v}")
    })
}

/// Checks that `key`'s value `v` is zero or positive ([`is_non_negative`]);
/// the error says "must be zero or positive, got `v`".
///
/// ```
/// use fibregrasp::validate::non_negative;
/// assert!(non_negative("lambda_um", 0.0).is_ok());
/// let e = non_negative("lambda_um", -1.0).unwrap_err();
/// assert_eq!(e.to_string(), "parameter `lambda_um`: must be zero or positive, got -1");
/// ```
pub fn non_negative(key: &str, v: f64) -> Result<(), ParamError> {
    check(is_non_negative(v), key, || {
        format!("must be zero or positive, got {v}")
    })
}

/// Parses `key`'s value `text` as an address:port to listen on; the error
/// quotes `text` and shows `example` (the key's default) as the form wanted.
///
/// ```
/// use fibregrasp::validate::socket_addr;
/// let a = socket_addr("listen", "127.0.0.1:7878", "127.0.0.1:7878").unwrap();
/// assert_eq!(a.port(), 7878);
/// let e = socket_addr("listen", "8080", "127.0.0.1:8080").unwrap_err();
/// assert_eq!(e.message, "\"8080\" is not an address:port such as 127.0.0.1:8080");
/// ```
pub fn socket_addr(key: &str, text: &str, example: &str) -> Result<SocketAddr, ParamError> {
    text.parse::<SocketAddr>().map_err(|_| {
        ParamError::new(
            key,
            format!("{text:?} is not an address:port such as {example}"),
        )
    })
}

/// Parses `key`'s value `text` as an IPv4 address.
///
/// ```
/// use fibregrasp::validate::ipv4_addr;
/// assert_eq!(ipv4_addr("address", "10.0.0.2").unwrap().octets(), [10, 0, 0, 2]);
/// let e = ipv4_addr("address", "cam1").unwrap_err();
/// assert_eq!(e.to_string(), "parameter `address`: `cam1` is not an IPv4 address");
/// ```
pub fn ipv4_addr(key: &str, text: &str) -> Result<Ipv4Addr, ParamError> {
    text.parse::<Ipv4Addr>()
        .map_err(|_| ParamError::new(key, format!("`{text}` is not an IPv4 address")))
}

/// The first name a serde message quotes in backticks ("unknown field `x`,
/// expected ...", "missing field `x`"), if it quotes one.
///
/// ```
/// use fibregrasp::validate::quoted_name;
/// assert_eq!(quoted_name("unknown field `l_mni_um`, expected `l_min_um`"), Some("l_mni_um"));
/// assert_eq!(quoted_name("invalid type: string \"x\", expected f64"), None);
/// assert_eq!(quoted_name("a lone ` backtick"), None);
/// ```
pub fn quoted_name(message: &str) -> Option<&str> {
    let start = message.find('`')?;
    let len = message[start + 1..].find('`')?;
    Some(&message[start + 1..start + 1 + len])
}

/// Best-effort name of the key a TOML error is about, for messages: the name
/// its message quotes, or `(config)`.
///
/// ```
/// use fibregrasp::validate::key_of_toml_error;
/// let e = toml::from_str::<fibregrasp::analysis::params::AnalysisParams>("l_mni_um = 3").unwrap_err();
/// assert_eq!(key_of_toml_error(&e), "l_mni_um");
/// let e = toml::from_str::<fibregrasp::analysis::params::AnalysisParams>("= 3").unwrap_err();
/// assert_eq!(key_of_toml_error(&e), "(config)");
/// ```
pub fn key_of_toml_error(e: &toml::de::Error) -> String {
    quoted_name(e.message()).unwrap_or("(config)").to_string()
}

/// Where in a TOML text an error is: its line and column (from 1) and, as
/// far as the text tells, the full key (`analysis.threshold`) of the line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TomlPlace {
    /// The line, from 1.
    pub line: usize,
    /// The column (in characters), from 1.
    pub column: usize,
    /// The full key: the table's header and the key of the line, or the
    /// header itself when the line is one.
    pub key: Option<String>,
}

/// Where `e` is in `text`, when the parser said (most errors but a missing
/// key carry a span).
///
/// ```
/// use fibregrasp::validate::toml_place;
/// let text = "[server]\nlisten = \"x\"\n\n[analysis]\nthreshold = \"seventy\"\n";
/// let e = toml::from_str::<fibregrasp::config::RawConfig>(text).unwrap_err();
/// let place = toml_place(text, &e).unwrap();
/// assert_eq!((place.line, place.column), (5, 13));
/// assert_eq!(place.key.as_deref(), Some("analysis.threshold"));
/// ```
pub fn toml_place(text: &str, e: &toml::de::Error) -> Option<TomlPlace> {
    let start = e.span()?.start.min(text.len());
    let before = text.get(..start)?;
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    let this_line = text[line_start..].lines().next().unwrap_or("");
    let header = |l: &str| {
        let l = l.trim();
        let inner = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]"));
        let inner = inner.or_else(|| l.strip_prefix('[').and_then(|r| r.strip_suffix(']')));
        inner.map(|h| h.trim().to_string())
    };
    let table = text[..line_start].lines().rev().find_map(|l| {
        if l.trim_start().starts_with('[') {
            header(l)
        } else {
            None
        }
    });
    // An error inside a comment is about no key.
    let in_comment =
        comment_start(this_line).is_some_and(|c| this_line[..c].chars().count() < column);
    let key = if in_comment {
        None
    } else if this_line.trim_start().starts_with('[') {
        header(this_line).or_else(|| Some(this_line.trim().to_string()))
    } else {
        let own = this_line
            .split_once('=')
            .map(|(k, _)| k.trim().trim_matches('"').to_string())
            .filter(|k| !k.is_empty())
            .or_else(|| quoted_name(e.message()).map(str::to_string));
        own.map(|k| match &table {
            Some(t) => format!("{t}.{k}"),
            None => k,
        })
    };
    // A key written with a control character in it names nothing a
    // reader could find: the message and the place say what is wrong.
    // Nor does one that a comment's text made (a control character before
    // the `#` hides the comment from the test above).
    let key = key.filter(|k| !k.chars().any(char::is_control) && !k.contains('#'));
    Some(TomlPlace { line, column, key })
}

/// Where a line's comment begins (the byte of its `#`), if it has one: the
/// first `#` outside a quoted string.
///
/// ```
/// use fibregrasp::validate::comment_start;
/// assert_eq!(comment_start("x = 1 # one"), Some(6));
/// assert_eq!(comment_start("token = \"a#b\" # c"), Some(14));
/// assert_eq!(comment_start("x = 1"), None);
/// ```
pub fn comment_start(line: &str) -> Option<usize> {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' && q == '"' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None if c == '#' => return Some(i),
            None if c == '"' || c == '\'' => quote = Some(c),
            None => {}
        }
    }
    None
}

/// What a TOML error says is wrong, in words: the parser's message on one
/// line, or, where the parser has none (a control character, the file
/// ending early), what is at the place of the error.
///
/// ```
/// use fibregrasp::validate::toml_message;
/// let text = "# a comment\r with a lone CR\n";
/// let e = toml::from_str::<toml::Table>(text).unwrap_err();
/// assert!(toml_message(text, &e).contains("carriage return"), "{}", toml_message(text, &e));
/// let text = "[web]\nlisten =";
/// let e = toml::from_str::<toml::Table>(text).unwrap_err();
/// assert!(toml_message(text, &e).contains("the file ends"), "{}", toml_message(text, &e));
/// let e = toml::from_str::<toml::Table>("x = 1.5.2").unwrap_err();
/// assert!(!toml_message("x = 1.5.2", &e).is_empty());
/// ```
pub fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let message = plain_words(&e.message().trim().replace('\n', "; "));
    if !message.is_empty() {
        return message;
    }
    let start = e.span().map_or(text.len(), |s| s.start.min(text.len()));
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let in_comment = comment_start(line).is_some_and(|c| line_start + c < start);
    let place = if in_comment { "in a comment" } else { "here" };
    let rest = text.get(start..).unwrap_or("");
    match rest.chars().next() {
        None => "the file ends here, before this line is complete (a value or a closing \
                 bracket or quote is missing: is the file cut off?)"
            .to_string(),
        Some('\r') => format!(
            "a carriage return (CR) not followed by a line feed is not allowed {place}: \
             lines end with LF or CR LF"
        ),
        Some(c) if c.is_control() => format!(
            "the control character U+{:04X}{} is not allowed {place} (TOML allows only tabs \
             among control characters)",
            c as u32,
            match c {
                '\u{7f}' => " (DEL)",
                '\0' => " (NUL)",
                _ => "",
            }
        ),
        Some(c) => format!("unexpected {c:?} {place}"),
    }
}

/// A serde message in the configuration's words: the Rust type a key
/// wants named for what it holds (`expected u32` → `expected a whole
/// number`), the rest as it is.
///
/// ```
/// use fibregrasp::validate::plain_words;
/// assert_eq!(
///     plain_words("invalid type: floating point `70.5`, expected u8"),
///     "invalid type: floating point `70.5`, expected a whole number (0..=255)"
/// );
/// assert_eq!(plain_words("invalid type: string \"x\", expected f64"), "invalid type: string \"x\", expected a number");
/// ```
pub fn plain_words(message: &str) -> String {
    let mut out = message.replace(
        "number too large to fit in target type",
        "the number is too large for this key",
    );
    for (ty, words) in [
        ("u8", "a whole number (0..=255)"),
        ("u16", "a whole number (0..=65535)"),
        ("u32", "a whole number (0..=4294967295)"),
        ("u64", "a whole number of 0 or more"),
        ("usize", "a whole number of 0 or more"),
        ("i64", "a whole number"),
        ("f64", "a number"),
        ("f32", "a number"),
    ] {
        let from = format!("expected {ty}");
        if let Some(i) = out.find(&from) {
            let end = i + from.len();
            let at_word_end = out[end..]
                .chars()
                .next()
                .is_none_or(|c| !c.is_alphanumeric());
            if at_word_end {
                out.replace_range(i..end, &format!("expected {words}"));
            }
        }
    }
    out
}

/// Where `full_key` is written in `text` ([`key_position`]), or else where
/// the nearest table around it is (its header, or its own key), so that an
/// error about a key left out still names a line: `None` only when no
/// part of the key is written.
///
/// ```
/// use fibregrasp::validate::written_place;
/// let text = "[source]\nkind = \"gige\"\n[source.gige]\nfeatures = {}\n";
/// assert_eq!(written_place(text, "source.gige.address"), Some((3, 1)));
/// assert_eq!(written_place(text, "source.kind"), Some((2, 1)));
/// assert_eq!(written_place(text, "server.token"), None);
/// ```
pub fn written_place(text: &str, full_key: &str) -> Option<(usize, usize)> {
    let mut key = full_key;
    loop {
        if let Some(p) = key_position(text, key) {
            return Some(p);
        }
        if let Some(p) = header_position(text, key) {
            return Some(p);
        }
        key = key.rsplit_once('.')?.0;
    }
}

/// The line and column of `[table]`'s header in `text`.
fn header_position(text: &str, table: &str) -> Option<(usize, usize)> {
    text.lines().enumerate().find_map(|(i, line)| {
        let t = line.trim_start();
        let name = t.strip_prefix('[')?.trim_start_matches('[');
        let name = name.split(']').next()?.trim();
        (name == table).then(|| (i + 1, line.chars().count() - t.chars().count() + 1))
    })
}

/// The line and column (from 1) where `full_key` (`server.max_clients`) is
/// set in `text`: under its table's header (`[server]`, or a parent table
/// with a dotted key), or as a dotted key at the top. For messages about a
/// value that parsed but is out of range.
///
/// ```
/// use fibregrasp::validate::key_position;
/// let text = "[server]\nlisten = \"x\"\n  max_clients = 0\n[source.replay]\nfps = 0\n";
/// assert_eq!(key_position(text, "server.max_clients"), Some((3, 3)));
/// assert_eq!(key_position(text, "source.replay.fps"), Some((5, 1)));
/// assert_eq!(key_position(text, "server.token"), None);
/// ```
pub fn key_position(text: &str, full_key: &str) -> Option<(usize, usize)> {
    let parts: Vec<&str> = full_key.split('.').collect();
    // Split into [table] and a (possibly dotted) key, the longest table first.
    for cut in (0..parts.len()).rev() {
        let (table, key) = (parts[..cut].join("."), parts[cut..].join("."));
        let mut in_table = cut == 0;
        for (i, line) in text.lines().enumerate() {
            let t = line.trim_start();
            if t.starts_with('[') {
                let name = t
                    .trim_start_matches('[')
                    .split(']')
                    .next()
                    .unwrap_or("")
                    .trim();
                in_table = name == table;
                continue;
            }
            if !in_table {
                continue;
            }
            if let Some(rest) = t.strip_prefix(key.as_str()) {
                if rest.trim_start().starts_with('=') {
                    let column = line.chars().count() - t.chars().count() + 1;
                    return Some((i + 1, column));
                }
            }
        }
    }
    None
}

/// The values a numeric key takes, declared once beside its section: the
/// section's check tests a value with [`contains`](Range::contains) and
/// words its error with the range's text, and the configuration reference
/// shows the same text, so that the page cannot say another range than
/// the check.
///
/// ```
/// use fibregrasp::validate::Range;
/// let r = Range::Within(1.0, 64.0);
/// assert!(r.contains(1.0) && r.contains(64.0) && !r.contains(0.0) && !r.contains(f64::NAN));
/// assert_eq!(r.to_string(), "1..=64");
/// assert_eq!(Range::AboveUpTo(0.0, 1000.0).to_string(), "(0, 1000]");
/// assert!(!Range::AboveUpTo(0.0, 1000.0).contains(0.0));
/// assert_eq!(Range::AtLeast(1.0).to_string(), "at least 1");
/// let w = Range::ZeroOrWithin(200.0, 600_000.0);
/// assert!(w.contains(0.0) && !w.contains(50.0));
/// assert_eq!(w.to_string(), "0 (off) or 200..=600000");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// From the first to the second, both included: `1..=64`.
    Within(f64, f64),
    /// Above the first, up to the second included: `(0, 1000]`.
    AboveUpTo(f64, f64),
    /// The number or more.
    AtLeast(f64),
    /// 0, which turns the key's feature off, or from the first to the
    /// second, both included.
    ZeroOrWithin(f64, f64),
}

impl Range {
    /// Whether `v` is a finite number in the range.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && match *self {
                Range::Within(lo, hi) => (lo..=hi).contains(&v),
                Range::AboveUpTo(lo, hi) => v > lo && v <= hi,
                Range::AtLeast(lo) => v >= lo,
                Range::ZeroOrWithin(lo, hi) => v == 0.0 || (lo..=hi).contains(&v),
            }
    }

    /// The span alone, without what 0 means: `200..=600000` of
    /// `ZeroOrWithin(200, 600000)`; the same as the whole for the others.
    pub fn span(&self) -> String {
        match *self {
            Range::ZeroOrWithin(lo, hi) => Range::Within(lo, hi).to_string(),
            other => other.to_string(),
        }
    }
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Range::Within(lo, hi) => write!(f, "{lo}..={hi}"),
            Range::AboveUpTo(lo, hi) => write!(f, "({lo}, {hi}]"),
            Range::AtLeast(lo) => write!(f, "at least {lo}"),
            Range::ZeroOrWithin(lo, hi) => write!(f, "0 (off) or {lo}..={hi}"),
        }
    }
}

/// A section's declared ranges: each key (relative to the section's
/// table) with its [`Range`].
pub type Ranges = &'static [(&'static str, Range)];

/// A key's value that a [`Range`] can hold: shown as it was written,
/// compared as an `f64`.
pub trait Number: Copy + std::fmt::Display {
    /// The value as an `f64`, to compare with a range's ends.
    fn as_f64(self) -> f64;
}

macro_rules! number {
    ($($t:ty),*) => {
        $(impl Number for $t {
            fn as_f64(self) -> f64 {
                self as f64
            }
        })*
    };
}
number!(u8, u16, u32, u64, usize);

impl Number for f64 {
    fn as_f64(self) -> f64 {
        self
    }
}

/// Checks that `key`'s value `v` is within `range`; the error says "must
/// be within `range``unit`, got `v`" (`unit` with its leading space, or
/// empty).
///
/// ```
/// use fibregrasp::validate::{within, Range};
/// assert!(within("max_viewers", 16usize, Range::Within(1.0, 1000.0), "").is_ok());
/// let e = within("channel_capacity", 0usize, Range::Within(1.0, 64.0), " frames").unwrap_err();
/// assert_eq!(e.message, "must be within 1..=64 frames, got 0");
/// ```
pub fn within<T: Number>(key: &str, v: T, range: Range, unit: &str) -> Result<(), ParamError> {
    check(range.contains(v.as_f64()), key, || {
        format!("must be within {range}{unit}, got {v}")
    })
}
