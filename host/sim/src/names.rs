//! Enums whose values have names on the command line and in files. The
//! binary turns any of them into a command-line choice with its help; the
//! library parses and prints them without knowing of the command line.

/// An enum whose values are named: every value, its name and one line on
/// what it is.
pub trait Named: Copy + Eq + Send + Sync + 'static {
    /// Every value, in the order they are listed.
    const ALL: &'static [Self];

    /// Its name.
    fn name(self) -> &'static str;

    /// What it is, for `--help`.
    fn help(self) -> &'static str;

    /// The value named `name`, if one is.
    fn of_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == name)
    }

    /// Every value's name, joined by `, `.
    fn names() -> String {
        let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
        names.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::integrator::IntegratorKind;

    #[test]
    fn every_name_finds_its_value_and_no_other_name_does() {
        for &kind in IntegratorKind::ALL {
            assert_eq!(IntegratorKind::of_name(kind.name()), Some(kind));
            assert!(!kind.help().is_empty());
        }
        assert_eq!(IntegratorKind::of_name("euler"), None);
        assert_eq!(
            IntegratorKind::names(),
            "phystwin, xpbd, pd, phystwin-double"
        );
    }
}
