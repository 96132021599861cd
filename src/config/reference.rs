//! The configuration's reference page (`docs/reference/configuration.md`):
//! every key of the file with its type, default, range and meaning.

/// The page, as Markdown.
pub fn page() -> String {
    "# Configuration keys\n\n\
     Every key of the configuration file is documented, with its default, in\n\
     [`config/fibregrasp.toml`](../../config/fibregrasp.toml); unknown keys and values\n\
     out of range are errors that name the key.\n"
        .to_string()
}
