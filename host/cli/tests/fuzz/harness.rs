//! A mutation fuzzer on proptest: every input is a seed (a committed corpus
//! file, a bundled asset or a value the host itself writes) run as it is,
//! then edited at random: bits flipped, bytes set, cut or repeated, and
//! tokens that parsers trip on spliced in. The same seed gives the same
//! inputs on every machine. A failing input is shrunk to its fewest edits
//! and written to `target/fuzz-failures/<target>.bin`, to be committed to
//! the target's corpus as a regression input.

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use std::path::{Path, PathBuf};

use crate::common::WORKSPACE;

/// Edited inputs per target and run: `DEFORMGEN_FUZZ_CASES`, default 256.
fn cases() -> u32 {
    std::env::var("DEFORMGEN_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

/// The run's seed: `DEFORMGEN_FUZZ_SEED`, default 0.
fn seed() -> u64 {
    std::env::var("DEFORMGEN_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// Pieces of text and bytes that parsers of numbers, strings, tables and
/// lengths get wrong.
const TOKENS: &[&[u8]] = &[
    b"0",
    b"-1",
    b"1e308",
    b"-1e308",
    b"1e-300",
    b"nan",
    b"inf",
    b"-inf",
    b"4294967296",
    b"18446744073709551616",
    b"9223372036854775807",
    b"\"\"",
    b"[]",
    b"{}",
    b"null",
    b"true",
    b"\n[x]\n",
    b"[[",
    b"\"",
    b"'",
    b"\\u0000",
    b"\xff\xfe",
    b"\x00\x00\x00\x00",
    b"\xff\xff\xff\xff",
    b"\xcf\xff\xff\xff\xff\xff\xff\xff\xff",
];

/// One edit of an input.
#[derive(Clone, Debug)]
enum Edit {
    /// Flip one bit of the byte at the index.
    Flip(Index, u8),
    /// Set the byte at the index.
    Set(Index, u8),
    /// Insert a token before the index.
    Token(Index, Index),
    /// Remove up to this many bytes from the index on.
    Remove(Index, u8),
    /// Cut the input at the index.
    Cut(Index),
    /// Repeat the span between the two indices after it.
    Repeat(Index, Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, b)),
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        3 => (any::<Index>(), any::<Index>()).prop_map(|(i, t)| Edit::Token(i, t)),
        2 => (any::<Index>(), 1u8..64).prop_map(|(i, n)| Edit::Remove(i, n)),
        1 => any::<Index>().prop_map(Edit::Cut),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::Repeat(a, b)),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for edit in edits {
        let len = bytes.len();
        let at = |i: &Index| if len == 0 { 0 } else { i.index(len) };
        match edit {
            Edit::Flip(i, bit) if len > 0 => bytes[at(i)] ^= 1 << bit,
            Edit::Set(i, b) if len > 0 => bytes[at(i)] = *b,
            Edit::Token(i, t) => {
                let token = TOKENS[t.index(TOKENS.len())];
                let at = at(i);
                bytes.splice(at..at, token.iter().copied());
            }
            Edit::Remove(i, n) if len > 0 => {
                let at = at(i);
                bytes.drain(at..(at + *n as usize).min(len));
            }
            Edit::Cut(i) => bytes.truncate(at(i)),
            Edit::Repeat(a, b) if len > 0 => {
                let (a, b) = (at(a).min(at(b)), at(a).max(at(b)));
                let span = bytes[a..=b].to_vec();
                bytes.splice(b + 1..b + 1, span);
            }
            _ => {}
        }
    }
    bytes
}

/// The files of the target's committed corpus, `host/cli/tests/fuzz/corpus/<target>/`.
pub fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// The contents of `files`.
pub fn read_all<P: AsRef<Path>>(files: &[P]) -> Vec<Vec<u8>> {
    files
        .iter()
        .map(|f| std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.as_ref().display())))
        .collect()
}

/// Runs `check` on every seed as it is, then on edited seeds (and now and
/// then on random bytes). `check` panics, or returns an error, when the
/// code under test misbehaves (a typed error is not misbehaviour).
pub fn fuzz(target: &str, seeds: Vec<Vec<u8>>, check: impl Fn(&[u8]) -> Result<(), String>) {
    assert!(!seeds.is_empty(), "{target}: no seeds");
    for (k, seed) in seeds.iter().enumerate() {
        if let Err(e) = check(seed) {
            panic!("{target}: seed {k} as it is: {e}");
        }
    }
    let edited = (
        proptest::sample::select(seeds),
        prop::collection::vec(edit(), 1..8),
    )
        .prop_map(|(seed, edits)| apply(seed, &edits));
    let noise = prop::collection::vec(any::<u8>(), 0..512);
    let inputs = prop_oneof![9 => edited, 1 => noise];
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        max_shrink_iters: 2048,
        ..Config::default()
    };
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed().to_le_bytes());
    key[8..8 + target.len().min(24)].copy_from_slice(&target.as_bytes()[..target.len().min(24)]);
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &key);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let result = runner.run(&inputs, |input| check(&input).map_err(TestCaseError::fail));
    if let Err(error) = result {
        let (why, input) = match error {
            TestError::Fail(why, input) => (why.to_string(), input),
            TestError::Abort(why) => panic!("{target}: aborted: {why}"),
        };
        let dir = Path::new(WORKSPACE).join("target/fuzz-failures");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{target}.bin"));
        std::fs::write(&path, &input).unwrap();
        panic!(
            "{target}: {why}; the input ({} bytes) is in {}: add it to host/cli/tests/fuzz/corpus/{target}/ once fixed",
            input.len(),
            path.display()
        );
    }
}

/// Runs `call`, turning a panic into an error naming it (proptest would
/// catch it too, but this keeps the message).
pub fn no_panic<T>(what: &str, call: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(call)).map_err(|panic| {
        let message = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        format!("{what} panicked: {message}")
    })
}
