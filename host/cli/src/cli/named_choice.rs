//! Library enums as command-line choices: their names are the possible
//! values, each with its help line, and a name outside them is refused
//! with clap's own message, listing them. The library knows no clap.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use deformgen_warp_math::{Preset, Query};

use crate::names::Named;

/// The choice among `all`, each named by `name` and explained by `help`.
fn listed<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
    help: fn(T) -> &'static str,
) -> impl TypedValueParser<Value = T> {
    let possible = all
        .iter()
        .map(move |&v| PossibleValue::new(name(v)).help(help(v)));
    PossibleValuesParser::new(possible).map(move |given: String| {
        // The parser above admits the names only.
        all.iter()
            .copied()
            .find(|&v| name(v) == given)
            .expect("a possible value names a value")
    })
}

/// The choice of a [`Named`] enum: `#[arg(value_parser = named::<T>())]`.
pub fn named<T: Named>() -> impl TypedValueParser<Value = T> {
    listed(T::ALL, T::name, T::help)
}

/// `--preset`: the synthesis presets (the warp plugins' shared crate, which
/// knows no command line, defines them).
pub fn preset() -> impl TypedValueParser<Value = Preset> {
    listed(&Preset::ALL, Preset::name, Preset::help)
}

/// `--query`: where a warp queries each pose.
pub fn query() -> impl TypedValueParser<Value = Query> {
    listed(&Query::ALL, Query::name, Query::help)
}
