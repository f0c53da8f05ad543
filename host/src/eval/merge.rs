//! `deformgen eval-merge`: the shards of one evaluation (`eval --shard i/n`)
//! joined into one `episodes.jsonl` (in episode order) and one
//! `summary.json`, equal to an unsharded run's apart from its times.

use std::path::{Path, PathBuf};
use thiserror::Error;

use super::results::{EpisodeResult, RunHead, Summary};
use super::{EPISODES_FILE, ROLLOUTS_DIR, SUMMARY_FILE};
use crate::io::atomic::{WriteError, write_json, write_json_lines};

/// Why shards could not be merged.
#[derive(Debug, Error)]
pub enum EvalMergeError {
    /// A shard's file is missing or unreadable.
    #[error("cannot read {path}: {detail} (is it a finished `deformgen eval --shard` folder?)")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// A shard was made with other settings than the first.
    #[error(
        "{path} was made with another {field} than {first}; only shards of one evaluation can be merged"
    )]
    Mismatch {
        /// The shard.
        path: PathBuf,
        /// The first shard.
        first: PathBuf,
        /// The setting that differs.
        field: &'static str,
    },
    /// A shard is given twice, or is of another split.
    #[error("{path} is shard {index}/{count}, given twice or from another split of the run")]
    Duplicate {
        /// The shard.
        path: PathBuf,
        /// Its index.
        index: u64,
        /// Its count of shards.
        count: u64,
    },
    /// A shard is not given.
    #[error("shard {index}/{count} is missing; give every shard's folder")]
    Missing {
        /// The missing shard.
        index: u64,
        /// Shards in all.
        count: u64,
    },
    /// A shard's episodes are not its own.
    #[error("{path}: episode {episode} does not belong to shard {index}/{count}")]
    ForeignEpisode {
        /// The shard.
        path: PathBuf,
        /// The episode.
        episode: u64,
        /// The shard's index.
        index: u64,
        /// Shards in all.
        count: u64,
    },
    /// The output folder holds an evaluation already.
    #[error("{0} already holds an evaluation: give another --out or remove it")]
    Exists(PathBuf),
    /// A result could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A recording could not be copied.
    #[error("cannot copy {from} to {to}: {detail}")]
    Copy {
        /// The recording.
        from: PathBuf,
        /// Where it was going.
        to: PathBuf,
        /// Why.
        detail: String,
    },
}

/// One shard, read.
struct ShardRun {
    dir: PathBuf,
    summary: Summary,
    results: Vec<EpisodeResult>,
}

fn read_shard(dir: &Path) -> Result<ShardRun, EvalMergeError> {
    let read = |name: &str| {
        let path = dir.join(name);
        std::fs::read_to_string(&path).map_err(|e| EvalMergeError::Read {
            path: path.clone(),
            detail: e.to_string(),
        })
    };
    let bad = |name: &str, detail: String| EvalMergeError::Read {
        path: dir.join(name),
        detail,
    };
    let summary: Summary =
        serde_json::from_str(&read(SUMMARY_FILE)?).map_err(|e| bad(SUMMARY_FILE, e.to_string()))?;
    let results = read(EPISODES_FILE)?
        .lines()
        .filter(|line| !line.trim().is_empty())
        .map(|line| serde_json::from_str(line).map_err(|e| bad(EPISODES_FILE, e.to_string())))
        .collect::<Result<Vec<EpisodeResult>, _>>()?;
    Ok(ShardRun {
        dir: dir.into(),
        summary,
        results,
    })
}

/// The setting in which `head` differs from `first`, if any (the shard,
/// the episodes it was asked for and its policy's address are its own).
fn differing(head: &RunHead, first: &RunHead) -> Option<&'static str> {
    if head.task != first.task {
        Some("task")
    } else if head.protocol != first.protocol {
        Some("protocol")
    } else if head.replan != first.replan {
        Some("replan")
    } else if head.max_frames != first.max_frames {
        Some("frame limit")
    } else if head.images != first.images {
        Some("images")
    } else {
        None
    }
}

/// Checks that `shards` are every shard of one evaluation, once each (a
/// run without `--shard` is the one shard of itself).
fn check_shards(shards: &[ShardRun]) -> Result<u64, EvalMergeError> {
    let shard_of = |s: &ShardRun| s.summary.head.shard.unwrap_or([0, 1]);
    let [_, count] = shard_of(&shards[0]);
    let mut seen = vec![false; count as usize];
    for s in shards {
        let [index, n] = shard_of(s);
        if let Some(field) = differing(&s.summary.head, &shards[0].summary.head) {
            return Err(EvalMergeError::Mismatch {
                path: s.dir.clone(),
                first: shards[0].dir.clone(),
                field,
            });
        }
        if n != count || std::mem::replace(&mut seen[index as usize], true) {
            return Err(EvalMergeError::Duplicate {
                path: s.dir.clone(),
                index,
                count: n,
            });
        }
        if let Some(r) = s.results.iter().find(|r| r.episode % count != index) {
            return Err(EvalMergeError::ForeignEpisode {
                path: s.dir.clone(),
                episode: r.episode,
                index,
                count,
            });
        }
    }
    match seen.iter().position(|s| !s) {
        Some(missing) => Err(EvalMergeError::Missing {
            index: missing as u64,
            count,
        }),
        None => Ok(count),
    }
}

/// Copies the shards' recordings into `out/rollouts/`.
fn copy_recordings(shards: &[ShardRun], out: &Path) -> Result<(), EvalMergeError> {
    for s in shards {
        let from_dir = s.dir.join(ROLLOUTS_DIR);
        let Ok(entries) = std::fs::read_dir(&from_dir) else {
            continue;
        };
        let to_dir = out.join(ROLLOUTS_DIR);
        for entry in entries.flatten() {
            let (from, to) = (entry.path(), to_dir.join(entry.file_name()));
            std::fs::create_dir_all(&to_dir)
                .and_then(|_| std::fs::copy(&from, &to))
                .map_err(|e| EvalMergeError::Copy {
                    from: from.clone(),
                    to: to.clone(),
                    detail: e.to_string(),
                })?;
        }
    }
    Ok(())
}

/// Joins the evaluation shards in `dirs` into `out`: their episodes in
/// episode order and the summary of them all. The shards ran side by side,
/// so the wall time is the longest shard's; the policy is the shards'
/// common address, or their addresses joined by commas when each had its
/// own server.
pub fn merge_evaluations(dirs: &[PathBuf], out: &Path) -> Result<Summary, EvalMergeError> {
    if out.join(EPISODES_FILE).exists() || out.join(SUMMARY_FILE).exists() {
        return Err(EvalMergeError::Exists(out.into()));
    }
    let shards = dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>, _>>()?;
    check_shards(&shards)?;
    let mut results: Vec<EpisodeResult> = shards.iter().flat_map(|s| s.results.clone()).collect();
    results.sort_by_key(|r| r.episode);
    let mut policies: Vec<&str> = shards
        .iter()
        .map(|s| s.summary.head.policy.as_str())
        .collect();
    policies.dedup();
    let head = RunHead {
        policy: policies.join(","),
        episodes_requested: shards
            .iter()
            .map(|s| s.summary.head.episodes_requested)
            .sum(),
        shard: None,
        ..shards[0].summary.head.clone()
    };
    let wall_s = shards.iter().map(|s| s.summary.wall_s).fold(0.0, f64::max);
    let stopped = shards.iter().find_map(|s| s.summary.stopped.clone());
    let summary = Summary::of(head, &results, wall_s, stopped);
    std::fs::create_dir_all(out).map_err(|e| WriteError::Io {
        path: out.into(),
        source: e,
    })?;
    copy_recordings(&shards, out)?;
    write_json_lines(&out.join(EPISODES_FILE), &results)?;
    write_json(&out.join(SUMMARY_FILE), &summary)?;
    Ok(summary)
}
