//! A trained checkpoint as a policy: each observation's state (and
//! keypoints) goes into its episode's history, the network plans a chunk
//! every `replan` frames from the history (the image policy also from
//! that observation's two camera images, shrunk to the checkpoint's size),
//! and each observation is answered with the rest of the current chunk. Episodes keep their own history and plan,
//! so parallel evaluation workers do not disturb each other. Actions come
//! out with unit quaternions and the gripper in [0, 1], and pass the
//! evaluation's chunk check before they leave.

use candle_core::{Device, Tensor};
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

use super::PolicyKind;
use super::TrainError;
use super::checkpoint::{MODEL_FILE, PolicyConfig, load_tensors, read_config};
use super::images::{CAMERA_COUNT, shrink, to_network};
use super::network::Network;
use super::samples::observation_input;
use crate::names::Named;
use crate::policy::{PolicyAnswer, check_chunk};
use deformgen_ipc_schemas::services::policy::PolicyRequestHeader;

/// Episodes whose history a policy keeps at once (the oldest goes first).
const EPISODES_KEPT: usize = 64;

/// One episode's observations and current chunk.
#[derive(Default)]
struct EpisodeMemory {
    /// Observations, the most recent first.
    history: VecDeque<([f32; 8], Vec<f32>)>,
    /// The frame the current chunk was planned at, and the chunk.
    plan: Option<(u64, Vec<[f32; 8]>)>,
}

/// The policy description and the network of the checkpoint in `dir`, a
/// `keypoints` or an `image` policy.
pub fn load_checkpoint(dir: &Path) -> Result<(PolicyConfig, Network), TrainError> {
    let config = read_config(dir)?;
    let kind = PolicyKind::of_name(&config.policy);
    let known = kind.is_some();
    if !known || (kind == Some(PolicyKind::Image)) != config.image.is_some() {
        return Err(TrainError::Checkpoint {
            path: dir.join(super::checkpoint::CONFIG_FILE),
            reason: format!(
                "a `{}` policy{}; deformgen runs `keypoints` and `image` policies only",
                config.policy,
                if known { " without its image size" } else { "" }
            ),
        });
    }
    let path = dir.join(MODEL_FILE);
    let model = Network::from_named(&config, &load_tensors(&path)?)
        .map_err(|reason| TrainError::Checkpoint { path, reason })?;
    Ok((config, model))
}

/// A loaded checkpoint with each episode's history and plan.
pub struct TrainedPolicy {
    config: PolicyConfig,
    model: Network,
    replan: usize,
    episodes: BTreeMap<u64, EpisodeMemory>,
}

impl TrainedPolicy {
    /// The checkpoint in `dir`, planning anew every `replan` frames (1 to
    /// its chunk; the whole chunk when none).
    pub fn load(dir: &Path, replan: Option<usize>) -> Result<Self, TrainError> {
        let (config, model) = load_checkpoint(dir)?;
        let replan = replan.unwrap_or(config.shape.chunk);
        if replan == 0 || replan > config.shape.chunk {
            return Err(TrainError::Settings(format!(
                "--replan {replan}: give 1 to the checkpoint's chunk of {}",
                config.shape.chunk
            )));
        }
        Ok(Self {
            config,
            model,
            replan,
            episodes: BTreeMap::new(),
        })
    }

    /// Frames between new chunks.
    pub fn replan(&self) -> usize {
        self.replan
    }

    /// The policy's description.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// The answer to a request of the iceoryx2 policy service: the actions
    /// for the observation in its header and payload.
    pub fn answer(
        &mut self,
        header: &PolicyRequestHeader,
        payload: &[u8],
    ) -> Result<PolicyAnswer, String> {
        let Some(size) = self.config.image else {
            let environment = header.read_environment(payload)?;
            return self
                .act(header.episode, header.frame, header.state, &environment)
                .map(PolicyAnswer::Actions);
        };
        if header.camera_count as usize != CAMERA_COUNT || header.image_bytes() == 0 {
            return Err(format!(
                "the observation has {} camera images of {}x{}; the image policy needs both cameras (run eval with cameras, not `--cameras none`)",
                header.camera_count, header.image_width, header.image_height
            ));
        }
        let from = (header.image_width as usize, header.image_height as usize);
        let all = payload.get(..header.images_bytes()).ok_or_else(|| {
            format!(
                "the payload holds {} bytes; the header says {} of images",
                payload.len(),
                header.images_bytes()
            )
        })?;
        let mut images = vec![0; size.frame_bytes()];
        for (camera, out) in all
            .chunks_exact(header.image_bytes())
            .zip(images.chunks_exact_mut(size.camera_bytes()))
        {
            shrink(camera, from, size, out);
        }
        self.observe(header.episode, header.frame, header.state, &[], &images)
            .map(PolicyAnswer::Actions)
    }

    /// The actions for the observation of `frame` of `episode` by the
    /// keypoints policy: the rest of the chunk planned at this frame or up
    /// to `replan - 1` frames before.
    pub fn act(
        &mut self,
        episode: u64,
        frame: u64,
        state: [f32; 8],
        environment: &[f32],
    ) -> Result<Vec<[f32; 8]>, String> {
        self.observe(episode, frame, state, environment, &[])
    }

    /// The actions for an observation: its state, keypoints and images
    /// (those the policy reads; the others empty).
    fn observe(
        &mut self,
        episode: u64,
        frame: u64,
        state: [f32; 8],
        environment: &[f32],
        images: &[u8],
    ) -> Result<Vec<[f32; 8]>, String> {
        let shape = self.config.shape;
        if environment.len() != shape.environment_dim {
            return Err(format!(
                "the observation has {} keypoint values; the checkpoint was trained on {}",
                environment.len(),
                shape.environment_dim
            ));
        }
        if frame == 0 {
            self.episodes.remove(&episode);
        }
        if !self.episodes.contains_key(&episode) && self.episodes.len() >= EPISODES_KEPT {
            self.episodes.pop_first();
        }
        let mut memory = self.episodes.remove(&episode).unwrap_or_default();
        memory.history.push_front((state, environment.to_vec()));
        memory.history.truncate(shape.history);
        let stale = match &memory.plan {
            Some((planned, _)) => frame < *planned || frame >= planned + self.replan as u64,
            None => true,
        };
        if stale {
            memory.plan = Some((frame, self.plan_chunk(&memory.history, images)?));
        }
        let (planned, chunk) = memory.plan.as_ref().expect("planned above");
        let rest = chunk[(frame - planned) as usize..].to_vec();
        self.episodes.insert(episode, memory);
        Ok(rest)
    }

    /// A chunk from `history` (and the latest `images`): the network's
    /// output in robot units, made valid, checked.
    fn plan_chunk(
        &self,
        history: &VecDeque<([f32; 8], Vec<f32>)>,
        images: &[u8],
    ) -> Result<Vec<[f32; 8]>, String> {
        let shape = self.config.shape;
        let frames: Vec<([f32; 8], &[f32])> = history.iter().map(|(s, e)| (*s, &e[..])).collect();
        let input = observation_input(&shape, &self.config.normalisation, &frames);
        let fail = |e: candle_core::Error| e.to_string();
        let x = Tensor::from_vec(input, (1, shape.inputs()), &Device::Cpu).map_err(fail)?;
        let images = match self.config.image {
            None => None,
            Some(size) => {
                let mut values = Vec::with_capacity(images.len());
                to_network(images, &mut values);
                let shape = (CAMERA_COUNT, 3, size.height, size.width);
                Some(Tensor::from_vec(values, shape, &Device::Cpu).map_err(fail)?)
            }
        };
        let mut out: Vec<f32> = self
            .model
            .forward(&x, images.as_ref())
            .and_then(|y| y.flatten_all())
            .and_then(|y| y.to_vec1())
            .map_err(fail)?;
        self.config.normalisation.action.denormalise(&mut out);
        for action in out.chunks_exact_mut(8) {
            let norm = action[3..7].iter().map(|q| q * q).sum::<f32>().sqrt();
            if norm > 0.0 {
                action[3..7].iter_mut().for_each(|q| *q /= norm);
            }
            action[7] = action[7].clamp(0.0, 1.0);
        }
        check_chunk(&out, shape.chunk, 8).map_err(|e| e.to_string())
    }
}
