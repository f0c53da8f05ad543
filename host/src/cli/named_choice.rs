//! A library enum as a command-line choice: its names are the possible
//! values, each with its help line, and a name outside them is refused
//! with clap's own message, listing them.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use std::marker::PhantomData;

use crate::names::Named;

/// The value parser of a [`Named`] enum: `#[arg(value_parser = named::<T>())]`.
#[derive(Clone, Copy, Debug)]
pub struct NamedChoice<T>(PhantomData<T>);

/// The parser of `T`'s names.
pub fn named<T: Named>() -> NamedChoice<T> {
    NamedChoice(PhantomData)
}

impl<T: Named> NamedChoice<T> {
    fn possible() -> impl Iterator<Item = PossibleValue> {
        T::ALL
            .iter()
            .map(|v| PossibleValue::new(v.name()).help(v.help()))
    }
}

impl<T: Named> TypedValueParser for NamedChoice<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let name = PossibleValuesParser::new(Self::possible()).parse_ref(cmd, arg, value)?;
        // The parser above admits the names only.
        Ok(T::of_name(&name).expect("a possible value names a value"))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(Self::possible()))
    }
}
