//! The TCP server speaking newline-delimited JSON.
