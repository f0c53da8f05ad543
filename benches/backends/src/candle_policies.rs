//! The two policies on candle.

use candle_core::{DType, Device, Module, Tensor};
use candle_nn::{AdamW, Conv2dConfig, Optimizer, ParamsAdamW, VarBuilder, VarMap};

use super::{BATCH, CHUNK, IMAGE, KEYPOINT_INPUTS, median_step};

/// Median step time of `policy`.
pub fn step_time(policy: &str) -> std::time::Duration {
    let device = Device::Cpu;
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device);
    let target = Tensor::randn(0f32, 1.0, (BATCH, CHUNK), &device).unwrap();
    let forward: Box<dyn Fn() -> Tensor> = match policy {
        "keypoints" => {
            let l1 = candle_nn::linear(KEYPOINT_INPUTS, 256, vb.pp("l1")).unwrap();
            let l2 = candle_nn::linear(256, 256, vb.pp("l2")).unwrap();
            let l3 = candle_nn::linear(256, CHUNK, vb.pp("l3")).unwrap();
            let x = Tensor::randn(0f32, 1.0, (BATCH, KEYPOINT_INPUTS), &device).unwrap();
            Box::new(move || {
                let h = l1.forward(&x).unwrap().relu().unwrap();
                let h = l2.forward(&h).unwrap().relu().unwrap();
                l3.forward(&h).unwrap()
            })
        }
        _ => {
            let config = Conv2dConfig {
                stride: 2,
                padding: 1,
                ..Default::default()
            };
            let c1 = candle_nn::conv2d(6, 16, 4, config, vb.pp("c1")).unwrap();
            let c2 = candle_nn::conv2d(16, 32, 4, config, vb.pp("c2")).unwrap();
            let c3 = candle_nn::conv2d(32, 64, 4, config, vb.pp("c3")).unwrap();
            let (w, h) = IMAGE;
            let flat = 64 * h.div_ceil(8) * w.div_ceil(8);
            let l1 = candle_nn::linear(flat + 8, 256, vb.pp("l1")).unwrap();
            let l2 = candle_nn::linear(256, CHUNK, vb.pp("l2")).unwrap();
            let images = Tensor::randn(0f32, 1.0, (BATCH, 6, h, w), &device).unwrap();
            let state = Tensor::randn(0f32, 1.0, (BATCH, 8), &device).unwrap();
            Box::new(move || {
                let f = c1.forward(&images).unwrap().relu().unwrap();
                let f = c2.forward(&f).unwrap().relu().unwrap();
                let f = c3.forward(&f).unwrap().relu().unwrap();
                let f = f.flatten_from(1).unwrap();
                let f = Tensor::cat(&[&f, &state], 1).unwrap();
                let f = l1.forward(&f).unwrap().relu().unwrap();
                l2.forward(&f).unwrap()
            })
        }
    };
    let params = ParamsAdamW {
        lr: 1e-4,
        ..Default::default()
    };
    let mut optimiser = AdamW::new(varmap.all_vars(), params).unwrap();
    median_step(20, || {
        let loss = (forward() - &target).unwrap().abs().unwrap().mean_all().unwrap();
        optimiser.backward_step(&loss).unwrap();
    })
}
