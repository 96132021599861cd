//! Comparing shared secrets (the `[server] token`) without the comparison's
//! time telling how much of a guess was right.

/// Whether `a` and `b` are equal, in time independent of where they first
/// differ, so an answer's timing does not reveal a token byte by byte.
///
/// ```
/// use fibregrasp::secret::same_secret;
/// assert!(same_secret(b"s3cret", b"s3cret"));
/// assert!(!same_secret(b"s3cret", b"s3creT"));
/// assert!(!same_secret(b"s3cret", b"s3cre"));
/// ```
pub fn same_secret(a: &[u8], b: &[u8]) -> bool {
    let mut diff = (a.len() != b.len()) as u8;
    for i in 0..a.len().max(b.len()) {
        diff |= a.get(i).copied().unwrap_or(0) ^ b.get(i).copied().unwrap_or(0);
    }
    diff == 0
}
