//! What every error type of the crate shares: another crate's error kept
//! whole as the source of one of ours, and the one-line report of an
//! error with every source under it.

/// Another crate's error (iceoryx2's, an I/O error, a websocket error),
/// kept whole as the `#[source]` of one of ours.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// `error` and each of its sources, outermost first, joined by `: `; a
/// source whose text its parent already ends with is not repeated.
pub fn chain(error: &(dyn std::error::Error + 'static)) -> String {
    let mut report = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let text = cause.to_string();
        if !report.ends_with(&text) {
            report.push_str(": ");
            report.push_str(&text);
        }
        source = cause.source();
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("could not open the service")]
    struct Outer(#[source] std::io::Error);

    #[derive(Debug, thiserror::Error)]
    #[error("reading: {0}")]
    struct Repeats(#[source] std::io::Error);

    #[test]
    fn the_chain_names_every_source_once() {
        let io = || std::io::Error::other("permission denied");
        assert_eq!(
            chain(&Outer(io())),
            "could not open the service: permission denied"
        );
        assert_eq!(chain(&Repeats(io())), "reading: permission denied");
        assert_eq!(chain(&io()), "permission denied");
    }
}
