//! The two policies on burn's pure-Rust CPU backend (flex) with autodiff.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Distribution, Tensor, activation::relu};

use super::{BATCH, CHUNK, IMAGE, KEYPOINT_INPUTS, median_step};

#[derive(Module, Debug)]
struct Mlp {
    l1: Linear,
    l2: Linear,
    l3: Linear,
}

impl Mlp {
    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let h = relu(self.l1.forward(x));
        let h = relu(self.l2.forward(h));
        self.l3.forward(h)
    }
}

#[derive(Module, Debug)]
struct Cnn {
    c1: Conv2d,
    c2: Conv2d,
    c3: Conv2d,
    l1: Linear,
    l2: Linear,
}

impl Cnn {
    fn forward(&self, images: Tensor<4>, state: Tensor<2>) -> Tensor<2> {
        let f = relu(self.c1.forward(images));
        let f = relu(self.c2.forward(f));
        let f = relu(self.c3.forward(f));
        let f: Tensor<2> = f.flatten(1, 3);
        let f = Tensor::cat(vec![f, state], 1);
        self.l2.forward(relu(self.l1.forward(f)))
    }
}

fn conv(input: usize, output: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([input, output], [4, 4])
        .with_stride([2, 2])
        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(device)
}

/// Median step time of `policy`.
pub fn step_time(policy: &str) -> std::time::Duration {
    let device = Device::flex().autodiff();
    let target = Tensor::<2>::random([BATCH, CHUNK], Distribution::Normal(0.0, 1.0), &device);
    let mut optimiser = AdamWConfig::new().init();
    match policy {
        "keypoints" => {
            let mut model = Mlp {
                l1: LinearConfig::new(KEYPOINT_INPUTS, 256).init(&device),
                l2: LinearConfig::new(256, 256).init(&device),
                l3: LinearConfig::new(256, CHUNK).init(&device),
            };
            let x = Tensor::<2>::random([BATCH, KEYPOINT_INPUTS], Distribution::Normal(0.0, 1.0), &device);
            median_step(20, || {
                let loss = (model.forward(x.clone()) - target.clone()).abs().mean();
                let grads = GradientsParams::from_grads(loss.backward(), &model);
                model = optimiser.step(1e-4, model.clone(), grads);
            })
        }
        _ => {
            let (w, h) = IMAGE;
            let flat = 64 * h.div_ceil(8) * w.div_ceil(8);
            let mut model = Cnn {
                c1: conv(6, 16, &device),
                c2: conv(16, 32, &device),
                c3: conv(32, 64, &device),
                l1: LinearConfig::new(flat + 8, 256).init(&device),
                l2: LinearConfig::new(256, CHUNK).init(&device),
            };
            let images = Tensor::<4>::random([BATCH, 6, h, w], Distribution::Normal(0.0, 1.0), &device);
            let state = Tensor::<2>::random([BATCH, 8], Distribution::Normal(0.0, 1.0), &device);
            median_step(20, || {
                let loss = (model.forward(images.clone(), state.clone()) - target.clone()).abs().mean();
                let grads = GradientsParams::from_grads(loss.backward(), &model);
                model = optimiser.step(1e-4, model.clone(), grads);
            })
        }
    }
}
