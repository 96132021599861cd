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
/// let e = toml::from_str::<fibregrasp::params::AnalysisParams>("l_mni_um = 3").unwrap_err();
/// assert_eq!(key_of_toml_error(&e), "l_mni_um");
/// let e = toml::from_str::<fibregrasp::params::AnalysisParams>("= 3").unwrap_err();
/// assert_eq!(key_of_toml_error(&e), "(config)");
/// ```
pub fn key_of_toml_error(e: &toml::de::Error) -> String {
    quoted_name(e.message()).unwrap_or("(config)").to_string()
}
