//! The configuration file: any text either parses into a validated
//! configuration or gives an error naming the file; never a panic.
#![no_main]

use fibregrasp::config::Config;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Config::from_toml_str(text, "fuzz.toml") {
        Ok(cfg) => {
            // What parsed must also be valid (validation ran inside).
            assert!(cfg.validate("fuzz.toml").is_ok());
        }
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.contains("fuzz.toml"),
                "error does not name the file: {message}"
            );
        }
    }
});
