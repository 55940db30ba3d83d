//! How an error reads to a person: the chain of causes, each said once. Typed errors often
//! repeat their source in their own message ("cannot read X: No such file or directory") and
//! also expose it as their `source()`; printing the chain naively says the cause twice.

/// `e` and its causes joined by ": ", skipping a cause whose text the message already carries.
pub fn chain_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if text.is_empty() || out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read {path}: {source}")]
    struct ReadError {
        path: String,
        source: std::io::Error,
    }

    #[test]
    fn a_cause_the_message_already_says_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let e = anyhow::Error::new(ReadError {
            path: "set.json".into(),
            source: io,
        })
        .context("loading the pigment set");
        // The naive chain says the cause twice ...
        assert_eq!(
            format!("{e:#}")
                .matches("No such file or directory")
                .count(),
            2
        );
        // ... this says it once, after every distinct level.
        assert_eq!(
            chain_text(&e),
            "loading the pigment set: cannot read set.json: No such file or directory"
        );
    }

    #[test]
    fn distinct_causes_are_all_kept() {
        let e = anyhow::anyhow!("disk full").context("writing the plan");
        assert_eq!(chain_text(&e), "writing the plan: disk full");
    }
}
