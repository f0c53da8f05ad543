//! The SIMD instruction sets the simulator's kernels are built for, and the
//! one a run uses: the widest the CPU has, found when the simulator starts,
//! or the one `DEFORMGEN_SIMD` names (for tests and comparisons). One binary
//! serves every machine: the wide kernels are compiled with their target
//! features enabled function by function, and only called after the CPU
//! was seen to have them.

use serde::Serialize;
use std::fmt;
use thiserror::Error;

/// The environment variable that forces a level.
pub const SIMD_ENV: &str = "DEFORMGEN_SIMD";

/// A SIMD level, named by its instruction set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SimdLevel {
    /// x86-64's baseline: 4 lanes of f32 (SSE2).
    Sse2,
    /// 8 lanes of f32 (AVX2 with FMA).
    Avx2,
    /// 16 lanes of f32 (AVX-512 F).
    Avx512,
    /// aarch64's baseline: 4 lanes of f32 (NEON).
    Neon,
}

/// Why a SIMD level could not be used.
#[derive(Debug, Error, PartialEq)]
pub enum SimdError {
    /// The name is no level's.
    #[error(
        "{SIMD_ENV}={given} names no SIMD level: use one of sse2, avx2, avx512, neon (this CPU has {})",
        names(available)
    )]
    Unknown {
        /// What was given.
        given: String,
        /// The levels this CPU has.
        available: Vec<SimdLevel>,
    },
    /// The CPU lacks the level's instructions.
    #[error("this CPU has no {level} instructions: it has {}", names(available))]
    Unavailable {
        /// The level asked for.
        level: SimdLevel,
        /// The levels this CPU has.
        available: Vec<SimdLevel>,
    },
}

/// `levels` as a comma-separated list of names.
fn names(levels: &[SimdLevel]) -> String {
    let names: Vec<&str> = levels.iter().map(|l| l.name()).collect();
    names.join(", ")
}

impl SimdLevel {
    /// Every level, narrowest first.
    pub const ALL: [SimdLevel; 4] = [
        SimdLevel::Sse2,
        SimdLevel::Neon,
        SimdLevel::Avx2,
        SimdLevel::Avx512,
    ];

    /// Its name, as `DEFORMGEN_SIMD` takes it.
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Sse2 => "sse2",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
            SimdLevel::Neon => "neon",
        }
    }

    /// The level named `name`.
    pub fn from_name(name: &str) -> Option<SimdLevel> {
        Self::ALL.into_iter().find(|l| l.name() == name)
    }

    /// f32 lanes of one register.
    pub fn lanes(self) -> usize {
        match self {
            SimdLevel::Sse2 | SimdLevel::Neon => 4,
            SimdLevel::Avx2 => 8,
            SimdLevel::Avx512 => 16,
        }
    }

    /// Whether this CPU has the level's instructions.
    pub fn is_available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "aarch64")]
            SimdLevel::Neon => true,
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }

    /// The levels this CPU has, narrowest first.
    pub fn available() -> Vec<SimdLevel> {
        Self::ALL.into_iter().filter(|l| l.is_available()).collect()
    }

    /// The widest level this CPU has (on a CPU with none of them, the
    /// baseline of its architecture, which the kernels' portable code serves).
    pub fn widest() -> SimdLevel {
        Self::available()
            .pop()
            .unwrap_or(if cfg!(target_arch = "aarch64") {
                SimdLevel::Neon
            } else {
                SimdLevel::Sse2
            })
    }

    /// The level `name` names, if this CPU has it.
    pub fn parse(name: &str) -> Result<SimdLevel, SimdError> {
        SimdLevel::from_name(name)
            .ok_or_else(|| SimdError::Unknown {
                given: name.into(),
                available: Self::available(),
            })?
            .checked()
    }

    /// This level, if this CPU has it.
    pub fn checked(self) -> Result<SimdLevel, SimdError> {
        if self.is_available() {
            Ok(self)
        } else {
            Err(SimdError::Unavailable {
                level: self,
                available: Self::available(),
            })
        }
    }

    /// The level `DEFORMGEN_SIMD` forces, else the widest this CPU has.
    pub fn from_env() -> Result<SimdLevel, SimdError> {
        match std::env::var(SIMD_ENV) {
            Ok(name) if !name.is_empty() => Self::parse(&name),
            _ => Ok(Self::widest()),
        }
    }
}

impl fmt::Display for SimdLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_widest_is_available() {
        for level in SimdLevel::ALL {
            assert_eq!(SimdLevel::from_name(level.name()), Some(level));
        }
        assert!(SimdLevel::widest().is_available());
        assert!(SimdLevel::available().contains(&SimdLevel::widest()));
    }

    #[test]
    fn an_unknown_or_missing_level_is_refused_naming_the_available_ones() {
        let unknown = SimdLevel::parse("avx1024").unwrap_err();
        let said = unknown.to_string();
        assert!(
            said.contains("avx1024") && said.contains(SimdLevel::widest().name()),
            "{said}"
        );
        let foreign = if cfg!(target_arch = "aarch64") {
            SimdLevel::Avx2
        } else {
            SimdLevel::Neon
        };
        let missing = SimdLevel::parse(foreign.name()).unwrap_err();
        assert!(matches!(missing, SimdError::Unavailable { level, .. } if level == foreign));
        assert!(missing.to_string().contains(SimdLevel::widest().name()));
    }
}
