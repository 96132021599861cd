//! One request line, as the connection hands it to the server (UTF-8, no
//! newline, within the line limit): a command or an error with a code and a
//! message, never a panic; with a token configured, nothing without it
//! gets past the parser.
#![no_main]

use fibregrasp::server::cmd::Command;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(line) = std::str::from_utf8(data) else {
        return;
    };
    if line.contains('\n') {
        return;
    }
    match Command::parse(line) {
        Ok(_) => {}
        Err(e) => {
            assert!(!e.code.as_str().is_empty() && !e.message.is_empty());
            let doc: serde_json::Value =
                serde_json::from_str(&e.to_line()).expect("error lines are JSON");
            assert_eq!(doc["ok"], false);
        }
    }
    let authorised = Command::parse_authorised(line, Some("fuzz-secret"));
    if authorised.is_ok() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(
            v["token"], "fuzz-secret",
            "accepted without the token: {line}"
        );
    }
});
