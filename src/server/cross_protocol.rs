//! Lines of another protocol on the JSON-lines port: an HTTP request.
//!
//! A web page open in the bench's browser can make the browser send an HTTP
//! request to any port of 127.0.0.1 (`fetch(..., {mode: "no-cors", method:
//! "POST", body})`). Read as lines, its request line and headers are bad
//! JSON, but its body is a line like any other: without this check, a page
//! could send `{"cmd":"stage_move",...}` in a body and have it run. So the
//! server closes a connection as soon as a line looks like HTTP, as redis
//! does on `POST` and `Host:`, before it reads the body.
//!
//! No JSON request can look like HTTP: a JSON text starts with `{`, `[`,
//! `"`, a digit, `-`, `t`, `f`, `n` or white space, and neither an HTTP
//! method in capitals followed by a space nor `Name:` is valid JSON.
//!
//! ```
//! use fibregrasp::server::cross_protocol::is_http;
//! assert!(is_http("POST / HTTP/1.1"));
//! assert!(is_http("Host: 127.0.0.1:7878"));
//! assert!(is_http("content-type: text/plain"));
//! assert!(!is_http(r#"{"cmd":"latest"}"#));
//! assert!(!is_http("latest"));
//! ```

/// The methods of HTTP/1.1 (RFC 9110) and of HTTP/2's preface (`PRI`).
const METHODS: &[&str] = &[
    "GET", "HEAD", "POST", "PUT", "DELETE", "CONNECT", "OPTIONS", "TRACE", "PATCH", "PRI",
];

/// Whether `line` is an HTTP request line (`POST /x HTTP/1.1`, or a
/// method and a target) or a header field (`Host: ...`).
pub fn is_http(line: &str) -> bool {
    let line = line.trim_end_matches('\r');
    is_request_line(line) || is_header(line)
}

/// `METHOD SP target [SP HTTP/x]`, or anything ending ` HTTP/1.0`/`1.1`.
fn is_request_line(line: &str) -> bool {
    let mut words = line.split(' ');
    let method = words.next().unwrap_or("");
    let method_first = METHODS.contains(&method) && words.next().is_some_and(|t| !t.is_empty());
    method_first || line.ends_with(" HTTP/1.1") || line.ends_with(" HTTP/1.0")
}

/// A field name (RFC 9110's token characters, at least two of them)
/// directly followed by `:`.
fn is_header(line: &str) -> bool {
    let Some((name, _)) = line.split_once(':') else {
        return false;
    };
    name.len() >= 2
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"!#$%&'*+-.^_`|~".contains(&b))
        && name.bytes().any(|b| b.is_ascii_alphabetic())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_a_browser_or_curl_sends_is_http() {
        let request = "POST / HTTP/1.1\r\nHost: 127.0.0.1:7878\r\nUser-Agent: curl/8.5.0\r\n\
                       Accept: */*\r\nContent-Length: 30\r\n\
                       Content-Type: application/x-www-form-urlencoded\r\n\r\n";
        for line in request.split('\n').filter(|l| !l.trim().is_empty()) {
            assert!(is_http(line), "{line:?}");
        }
        for line in [
            "GET /events",
            "OPTIONS * HTTP/1.1",
            "PRI * HTTP/2.0",
            "sec-fetch-mode: no-cors",
            "Origin: http://evil.example",
        ] {
            assert!(is_http(line), "{line:?}");
        }
    }

    #[test]
    fn no_json_text_is_http() {
        for line in [
            r#"{"cmd":"latest"}"#,
            r#"  {"cmd":"status","token":"a: b"}"#,
            r#"["GET /"]"#,
            r#""Host: x""#,
            "12:30",
            "true",
            "null",
            "-1",
            "",
            "get / HTTP",
        ] {
            let json = serde_json::from_str::<serde_json::Value>(line).is_ok();
            assert!(!is_http(line), "{line:?} (valid JSON: {json})");
        }
    }
}
