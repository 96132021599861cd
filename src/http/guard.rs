//! Who may use the page: the `Host` a request names, and the token.
//!
//! - **Host**: a request must name the page by the address it reached
//!   (`127.0.0.1:8080`, or the machine's address when the page listens on
//!   every interface), by `localhost`/`127.0.0.1`/`[::1]` on loopback, or by
//!   a name in `[web] allowed_hosts`. Any other `Host` is refused (421): a
//!   web site that points a name of its own at this machine (DNS rebinding)
//!   gets nothing from a browser that opened it.
//! - **Token**: with `[server] token` set, every route needs it, as
//!   `Authorization: Bearer <token>` (curl, Prometheus) or as the cookie the
//!   page gets once: `/?token=<token>` answers `303 See Other` to `/` with an
//!   `HttpOnly`, `SameSite=Strict` cookie, which the browser then sends with
//!   the page's own requests (its events and pictures). Without it: 401.
//!   Tokens are compared in constant time ([`same_secret`]).

use std::net::SocketAddr;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use base64::Engine as _;

use crate::protocol::error::ErrorCode;
use crate::secret::same_secret;

use super::connections::PageConnection;
use super::json::error_json;

/// A name a request may give in `Host`: lower-case, IPv6 addresses in
/// brackets, with its port when one was given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostName {
    /// `localhost`, `127.0.0.1`, `[::1]`, `bench-pc.lab`.
    pub name: String,
    /// The port, when given (a `Host` without one means port 80).
    pub port: Option<u16>,
}

impl HostName {
    /// `host` or `host:port` (`[v6]` or `[v6]:port`); `None` when it is not one.
    pub fn parse(text: &str) -> Option<HostName> {
        let text = text.trim();
        let (name, port) = if let Some(rest) = text.strip_prefix('[') {
            let (inside, after) = rest.split_once(']')?;
            inside.parse::<std::net::Ipv6Addr>().ok()?;
            let port = match after {
                "" => None,
                p => Some(p.strip_prefix(':')?),
            };
            (format!("[{}]", inside.to_ascii_lowercase()), port)
        } else {
            match text.rsplit_once(':') {
                Some((n, p)) => (n.to_ascii_lowercase(), Some(p)),
                None => (text.to_ascii_lowercase(), None),
            }
        };
        let port = port.map(|p| p.parse::<u16>().ok()).unwrap_or(None);
        let name_ok = !name.is_empty()
            && (name.starts_with('[')
                || name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '.' || c == '_'));
        (name_ok && (port.is_some() || !text.contains(':') || text.ends_with(']')))
            .then_some(HostName { name, port })
    }
}

/// The page's gate: the names it answers to and the token it asks for.
#[derive(Debug, Clone)]
pub struct Guard {
    /// `[server] token`, when set: every route needs it.
    token: Option<String>,
    /// `[web] allowed_hosts`, parsed (validated with the configuration).
    allowed_hosts: Vec<HostName>,
}

/// The cookie's name carries the page's port: browsers keep cookies per
/// host, not per port, and two services on one machine may have two tokens.
fn cookie_name(port: u16) -> String {
    format!("fibregrasp_token_{port}")
}

impl Guard {
    /// A gate asking for `token` (when set) and allowing `allowed_hosts`
    /// besides the page's own address; names that do not parse are left out.
    pub fn new(token: Option<String>, allowed_hosts: &[String]) -> Guard {
        Guard {
            token,
            allowed_hosts: allowed_hosts
                .iter()
                .filter_map(|h| HostName::parse(h))
                .collect(),
        }
    }

    /// Whether `host` (a request's `Host`) names the page reached at `local`.
    pub fn host_allowed(&self, host: Option<&str>, local: SocketAddr) -> bool {
        let Some(given) = host.and_then(HostName::parse) else {
            return false;
        };
        let port = given.port.unwrap_or(80);
        let own = match local.ip() {
            std::net::IpAddr::V4(ip) => ip.to_string(),
            std::net::IpAddr::V6(ip) => match ip.to_ipv4_mapped() {
                Some(v4) => v4.to_string(),
                None => format!("[{ip}]"),
            },
        };
        let loopback = ["localhost", "127.0.0.1", "[::1]"];
        let ip_loopback = match local.ip() {
            std::net::IpAddr::V6(ip) => ip
                .to_ipv4_mapped()
                .map_or(ip.is_loopback(), |v4| v4.is_loopback()),
            ip => ip.is_loopback(),
        };
        if port == local.port()
            && (given.name == own || (ip_loopback && loopback.contains(&given.name.as_str())))
        {
            return true;
        }
        self.allowed_hosts
            .iter()
            .any(|a| a.name == given.name && a.port.unwrap_or(local.port()) == port)
    }

    /// What a request without the token, or with another, is told.
    fn unauthorized(&self) -> Response {
        let mut r = error_json(
            StatusCode::UNAUTHORIZED,
            ErrorCode::Unauthorized,
            "the page needs the service's token ([server] token): open /?token=<token> \
             once (the browser keeps it in a cookie), or send `Authorization: Bearer <token>`"
                .into(),
        );
        r.headers_mut()
            .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        r
    }

    /// Whether the request carries the token, as a Bearer header or the cookie.
    fn carries_token(token: &str, headers: &HeaderMap, port: u16) -> bool {
        let bearer = headers
            .get_all(header::AUTHORIZATION)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .filter_map(bearer_credentials)
            .any(|given| same_secret(given.as_bytes(), token.as_bytes()));
        let name = cookie_name(port);
        let cookie = headers
            .get_all(header::COOKIE)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(';'))
            .filter_map(|c| c.trim().split_once('='))
            .filter(|(n, _)| *n == name)
            .filter_map(|(_, v)| {
                base64::engine::general_purpose::URL_SAFE_NO_PAD
                    .decode(v)
                    .ok()
            })
            .any(|given| same_secret(&given, token.as_bytes()));
        bearer || cookie
    }

    /// `/?token=...`: the cookie and a redirect to `/` (so the token leaves
    /// the address bar), or 401 for another token.
    fn exchange(&self, token: &str, given: &str, port: u16) -> Response {
        if !same_secret(given.as_bytes(), token.as_bytes()) {
            return self.unauthorized();
        }
        let value = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(token);
        let cookie = format!(
            "{}={value}; Path=/; HttpOnly; SameSite=Strict",
            cookie_name(port)
        );
        let mut r = (StatusCode::SEE_OTHER, [(header::LOCATION, "/")]).into_response();
        if let Ok(v) = HeaderValue::from_str(&cookie) {
            r.headers_mut().insert(header::SET_COOKIE, v);
        }
        r.headers_mut()
            .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
        r
    }
}

/// The credentials of an `Authorization: Bearer <token>` header value: the
/// scheme's name is case-insensitive (`bearer`, `BEARER`), as every HTTP
/// authentication scheme's is (RFC 9110, 11.1); white space around the
/// token is not part of it.
fn bearer_credentials(value: &str) -> Option<&str> {
    let value = value.trim_start();
    let (scheme, rest) = value.split_at(value.find([' ', '\t'])?);
    scheme.eq_ignore_ascii_case("bearer").then(|| rest.trim())
}

/// The token in `/?token=...`, when the query has one.
fn query_token(query: Option<&str>) -> Option<String> {
    #[derive(serde::Deserialize)]
    struct Q {
        token: Option<String>,
    }
    let q = query?;
    let parsed: Q = axum::extract::Query::<Q>::try_from_uri(&format!("/?{q}").parse().ok()?)
        .ok()?
        .0;
    parsed.token
}

/// The middleware in front of every route: Host first, then the token.
pub async fn check(State(guard): State<Arc<Guard>>, request: Request, next: Next) -> Response {
    let local = request
        .extensions()
        .get::<PageConnection>()
        .map(|c| c.local);
    let host = request
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .map(str::to_owned)
        .or_else(|| request.uri().authority().map(|a| a.to_string()));
    let Some(local) = local else {
        return error_json(
            StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::Internal,
            "a request that came through no connection of the page".into(),
        );
    };
    if !guard.host_allowed(host.as_deref(), local) {
        tracing::debug!(
            host = host.as_deref().unwrap_or(""),
            "a page request for another host refused"
        );
        return error_json(
            StatusCode::MISDIRECTED_REQUEST,
            ErrorCode::UnknownHost,
            format!(
                "this page answers to its own address ({local}) and to the names in \
                 [web] allowed_hosts, not to Host {:?}: add it to [web] allowed_hosts to open \
                 the page under that name",
                host.as_deref().unwrap_or("")
            ),
        );
    }
    if let Some(token) = &guard.token {
        if request.uri().path() == "/" {
            if let Some(given) = query_token(request.uri().query()) {
                return guard.exchange(token, &given, local.port());
            }
        }
        if !Guard::carries_token(token, request.headers(), local.port()) {
            return guard.unauthorized();
        }
    }
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(addr: &str) -> SocketAddr {
        addr.parse().unwrap()
    }

    #[test]
    fn the_bearer_scheme_is_case_insensitive() {
        let token = "s3cret token";
        let with = |auth: &str| {
            let mut h = HeaderMap::new();
            h.insert(header::AUTHORIZATION, HeaderValue::from_str(auth).unwrap());
            Guard::carries_token(token, &h, 8080)
        };
        for ok in [
            "Bearer s3cret token",
            "bearer s3cret token",
            "BEARER s3cret token",
            "bEaReR   s3cret token ",
        ] {
            assert!(with(ok), "{ok}");
        }
        for bad in [
            "Bearer wrong",
            "Basic s3cret token",
            "Bearers3cret token",
            "s3cret token",
            "Bearer",
        ] {
            assert!(!with(bad), "{bad}");
        }
    }

    #[test]
    fn host_names_parse() {
        let h = |n: &str, p: Option<u16>| {
            Some(HostName {
                name: n.into(),
                port: p,
            })
        };
        assert_eq!(
            HostName::parse("LocalHost:8080"),
            h("localhost", Some(8080))
        );
        assert_eq!(HostName::parse("bench-pc.lab"), h("bench-pc.lab", None));
        assert_eq!(HostName::parse("[::1]:80"), h("[::1]", Some(80)));
        assert_eq!(HostName::parse("[::1]"), h("[::1]", None));
        for bad in ["", "a b:1", "x:port", "[nope]:1", "[::1]x", "a:1:2", "x/y"] {
            assert_eq!(HostName::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn the_page_answers_to_its_own_names_only() {
        let g = Guard::new(None, &["bench-pc.lab".into(), "viewer.lab:9000".into()]);
        let local = at("127.0.0.1:8080");
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "[::1]:8080",
            "bench-pc.lab:8080",
            "viewer.lab:9000",
        ] {
            assert!(g.host_allowed(Some(ok), local), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "localhost:8081",
            "127.0.0.1",
            "viewer.lab:8080",
            "x",
        ] {
            assert!(!g.host_allowed(Some(bad), local), "{bad}");
        }
        assert!(!g.host_allowed(None, local));
        // On a LAN address, that address (and not localhost).
        let lan = at("192.168.1.20:8080");
        assert!(g.host_allowed(Some("192.168.1.20:8080"), lan));
        assert!(!g.host_allowed(Some("localhost:8080"), lan));
    }

    #[test]
    fn the_token_is_taken_from_the_bearer_header_or_the_cookie() {
        let mut h = HeaderMap::new();
        assert!(!Guard::carries_token("s3cret", &h, 8080));
        h.insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("Bearer s3cret"),
        );
        assert!(Guard::carries_token("s3cret", &h, 8080));
        assert!(!Guard::carries_token("other", &h, 8080));
        let mut h = HeaderMap::new();
        let value = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode("s3cret");
        let c = format!("a=b; fibregrasp_token_8080={value}");
        h.insert(header::COOKIE, HeaderValue::from_str(&c).unwrap());
        assert!(Guard::carries_token("s3cret", &h, 8080));
        assert!(
            !Guard::carries_token("s3cret", &h, 8081),
            "another port's cookie"
        );
        assert_eq!(query_token(Some("token=a%20b&x=1")), Some("a b".into()));
        assert_eq!(query_token(Some("x=1")), None);
    }
}
