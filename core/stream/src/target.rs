//! `--rerun off|save[:PATH]|spawn|connect[:URL]|serve`: where a command's
//! recordings go.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use crate::error::StreamError;

/// Where recordings go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Nowhere.
    Off,
    /// An `.rrd` file: `None` means the command's default
    /// (`recordings/RUN-ID.rrd`). No viewer, no network.
    Save(Option<PathBuf>),
    /// Start the `rerun` viewer (from PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer or server over gRPC (default
    /// `rerun+http://127.0.0.1:9876/proxy`).
    Connect(Option<String>),
    /// Host a gRPC server and the web viewer on localhost and print their
    /// addresses; the command waits for Ctrl-C when it is done.
    Serve,
}

impl Default for Target {
    fn default() -> Self {
        Self::Save(None)
    }
}

impl FromStr for Target {
    type Err = StreamError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |why: &str| StreamError::Target { input: s.to_string(), why: why.to_string() };
        let (head, rest) = match s.split_once(':') {
            Some((h, r)) => (h, Some(r)),
            None => (s, None),
        };
        match (head, rest) {
            ("off", None) => Ok(Self::Off),
            ("save", None) => Ok(Self::Save(None)),
            ("save", Some("")) => Err(bad("the path after `save:` is empty")),
            ("save", Some(p)) => {
                if !p.ends_with(".rrd") {
                    return Err(bad("a Rerun recording's file name ends in .rrd"));
                }
                Ok(Self::Save(Some(PathBuf::from(p))))
            }
            ("spawn", None) => Ok(Self::Spawn),
            ("serve", None) => Ok(Self::Serve),
            ("connect", None) => Ok(Self::Connect(None)),
            ("connect", Some(u)) => {
                if !(u.starts_with("rerun://") || u.starts_with("rerun+http://") || u.starts_with("rerun+https://")) {
                    return Err(bad(
                        "the URL must start with rerun+http:// (for example rerun+http://127.0.0.1:9876/proxy)",
                    ));
                }
                Ok(Self::Connect(Some(u.to_string())))
            }
            ("off" | "spawn" | "serve", Some(_)) => Err(bad("this target takes nothing after a colon")),
            _ => Err(bad("unknown target")),
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Off => write!(f, "off"),
            Self::Save(None) => write!(f, "save"),
            Self::Save(Some(p)) => write!(f, "save:{}", p.display()),
            Self::Spawn => write!(f, "spawn"),
            Self::Connect(None) => write!(f, "connect"),
            Self::Connect(Some(u)) => write!(f, "connect:{u}"),
            Self::Serve => write!(f, "serve"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form_and_round_trips() {
        for s in
            ["off", "save", "save:out/a.rrd", "spawn", "connect", "connect:rerun+http://10.0.0.2:9876/proxy", "serve"]
        {
            let t: Target = s.parse().unwrap();
            assert_eq!(t.to_string(), s);
        }
        assert_eq!("save:x.rrd".parse::<Target>().unwrap(), Target::Save(Some("x.rrd".into())));
    }

    #[test]
    fn refuses_what_it_cannot_use() {
        for s in ["", "sav", "save:", "save:x.mcap", "spawn:now", "connect:http://x", "serve:9000"] {
            let e = s.parse::<Target>().unwrap_err().to_string();
            assert!(e.starts_with(&format!("--rerun {s}:")), "{e}");
        }
    }
}
