//! A method of an experiment: a `generate` method and its synthesis preset,
//! written `dg` or `dg@released`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use crate::names::Named;
use crate::pipeline::generate::GenerateMethod;
use crate::pipeline::preset::Preset;

/// A method and the preset its data is synthesised with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct MethodSpec {
    /// The method.
    pub method: GenerateMethod,
    /// The synthesis preset.
    pub preset: Preset,
}

impl MethodSpec {
    /// The method's name as `generate --method` spells it.
    pub fn method_name(self) -> &'static str {
        match self.method {
            GenerateMethod::Dg => "dg",
            GenerateMethod::DgStar => "dg-star",
            GenerateMethod::SmgStar => "smg-star",
            GenerateMethod::Src => "src",
        }
    }

    /// A name fit for folders and service names: `dg`, `dg-released`.
    pub fn folder(self) -> String {
        match self.preset {
            Preset::Default => self.method_name().into(),
            preset => format!("{}-{}", self.method_name(), preset.name()),
        }
    }

    /// The row label of the paper's table this method stands for, if any
    /// (the paper's methods under our default or its released preset).
    pub fn paper_method(self) -> Option<GenerateMethod> {
        match self.preset {
            Preset::Default | Preset::Released => Some(self.method),
            _ => None,
        }
    }
}

impl fmt::Display for MethodSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.preset {
            Preset::Default => write!(f, "{}", self.method_name()),
            preset => write!(f, "{}@{}", self.method_name(), preset.name()),
        }
    }
}

impl FromStr for MethodSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (method, preset) = s.split_once('@').unwrap_or((s, "default"));
        let method = GenerateMethod::of_name(method).ok_or_else(|| {
            format!("method `{s}`: the methods are src, smg-star, dg-star and dg, each optionally @PRESET")
        })?;
        let preset = Preset::of_name(preset).ok_or_else(|| {
            format!(
                "method `{s}`: the presets are default, paper, yawonly and released (as in dg@released)"
            )
        })?;
        if method == GenerateMethod::Src && preset != Preset::Default {
            return Err(format!(
                "method `{s}`: src is the source demonstration and has no preset"
            ));
        }
        Ok(Self { method, preset })
    }
}

impl TryFrom<String> for MethodSpec {
    type Error = String;

    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<MethodSpec> for String {
    fn from(m: MethodSpec) -> String {
        m.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_read_with_and_without_a_preset() {
        let dg: MethodSpec = "dg".parse().unwrap();
        assert_eq!(
            (dg.method, dg.preset),
            (GenerateMethod::Dg, Preset::Default)
        );
        let released: MethodSpec = "dg@released".parse().unwrap();
        assert_eq!(released.preset, Preset::Released);
        assert_eq!(released.to_string(), "dg@released");
        assert_eq!(released.folder(), "dg-released");
        assert!(
            "dg@fast"
                .parse::<MethodSpec>()
                .unwrap_err()
                .contains("presets")
        );
        assert!(
            "rigid"
                .parse::<MethodSpec>()
                .unwrap_err()
                .contains("smg-star")
        );
        assert!("src@released".parse::<MethodSpec>().is_err());
    }
}
