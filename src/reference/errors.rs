//! `errors.md`: every error code, from [`ErrorCode`] and its doc comments.

use super::fields::variants;
use super::result::schema_of;
use super::table;
use crate::protocol::error::ErrorCode;

/// The page.
pub fn page() -> String {
    let mut out = String::from(
        "# Error codes\n\n\
         An error is one line, `{\"ok\":false,\"error\":{\"code\":\"...\",\"message\":\"...\"}}`;\n\
         the code is for programs, the message for people. The TCP connection stays\n\
         usable unless the code says it is closed. The web pages answer the same body\n\
         with an HTTP status. Schema: [`error.json`](../schema/error.json).\n\n",
    );
    let docs = variants(&schema_of::<ErrorCode>());
    out.push_str(&table(
        &["code", "when"],
        &ErrorCode::ALL
            .iter()
            .map(|c| {
                let about = docs
                    .iter()
                    .find(|(n, _)| n == c.as_str())
                    .map(|(_, d)| d.clone())
                    .unwrap_or_default();
                vec![format!("`{c}`"), about]
            })
            .collect::<Vec<_>>(),
    ));
    out.trim_end().to_string() + "\n"
}
