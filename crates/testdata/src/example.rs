//! The command line of ivg's scene examples: `NAME SCENE [N1] [N2] …`, a
//! scene path then optional numbers by position, each with a default (an
//! unparsable number takes its default too).

use std::path::Path;
use std::str::FromStr;

/// The arguments an example was started with.
pub struct ExampleArgs {
    args: Vec<String>,
}

impl ExampleArgs {
    /// This process's arguments.
    pub fn from_env() -> ExampleArgs {
        ExampleArgs {
            args: std::env::args().collect(),
        }
    }

    /// The scene path (argument 1), or `usage` when there is none.
    pub fn scene(&self, usage: &str) -> Result<&Path, String> {
        self.args
            .get(1)
            .map(Path::new)
            .ok_or_else(|| usage.to_string())
    }

    /// Argument `i` parsed as a `T`, else `default`.
    pub fn number<T: FromStr>(&self, i: usize, default: T) -> T {
        self.args
            .get(i)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    }
}
