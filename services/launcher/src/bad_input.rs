//! The one error for a failure of the user's input (exit status 2) rather than of the run
//! (status 1): it carries its cause, so `inhand: error: …` prints the input and why, and a
//! caller can still look at what went wrong.

type Cause = Box<dyn std::error::Error + Send + Sync>;

#[derive(Debug, thiserror::Error)]
pub enum BadInput {
    /// The cause names the input itself (a config file's error names the file).
    #[error(transparent)]
    Cause(Cause),
    /// The input, then (as the error's source) why it is bad.
    #[error("{input}")]
    In {
        input: String,
        #[source]
        cause: Cause,
    },
    /// A rule of the command line itself, broken.
    #[error("{0}")]
    Rule(String),
}

impl BadInput {
    /// An input whose error says which input it is.
    pub fn cause(cause: impl Into<Cause>) -> Self {
        BadInput::Cause(cause.into())
    }

    /// `input` (a flag and its value, a file), bad because of `cause`.
    pub fn input(input: impl Into<String>, cause: impl Into<Cause>) -> Self {
        BadInput::In { input: input.into(), cause: cause.into() }
    }

    /// A rule of the command line, said in full.
    pub fn rule(message: impl Into<String>) -> Self {
        BadInput::Rule(message.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_input_and_its_cause_print_as_one_line_and_the_cause_is_kept() {
        let io = std::io::Error::new(std::io::ErrorKind::PermissionDenied, "permission denied");
        let e = anyhow::Error::new(BadInput::input("--out /root/x", io));
        assert_eq!(format!("{e:#}"), "--out /root/x: permission denied");
        let source = e.downcast_ref::<BadInput>().and_then(std::error::Error::source).expect("a cause");
        assert!(source.downcast_ref::<std::io::Error>().is_some());
        assert_eq!(
            format!("{:#}", anyhow::Error::new(BadInput::rule("--shard 3/2: K must be 1..N"))),
            "--shard 3/2: K must be 1..N"
        );
    }
}
