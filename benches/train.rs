//! One training step of the Decision Transformer (forward, backward, AdamW) on random
//! chunks, in samples per second: `base` (the paper's size) at batch 32, `small` and
//! `medium-heuristic` at batch 64, on flex and, when built with `--features tch`, on
//! LibTorch's CPU. `DTZOO_BENCH_BACKENDS=flex,tch` picks the backends. Beside them,
//! `matmul_peak`: what the same backend's f32 matrix products reach on this CPU (FLOP/s
//! as criterion's elements/s), the peak a training step's own FLOP/s is a share of.

use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Bool, Device, Tensor, TensorData};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dtzoo::model::{DecisionTransformer, Input, ModelConfig};
use dtzoo::train::Backend;
use dtzoo::zoo::Variant;
use rand::{Rng, SeedableRng};
use std::path::Path;
use std::time::Duration;

fn batch(c: &ModelConfig, b: usize, device: &Device) -> (Input, Tensor<2, Bool>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (k, n) = (c.context, c.planes * c.obs_size * c.obs_size);
    let obs: Vec<f32> = (0..b * k * n)
        .map(|_| f32::from(rng.random_bool(0.2)))
        .collect();
    let rtg: Vec<f32> = (0..b * k).map(|_| rng.random_range(-40.0..20.0)).collect();
    let act: Vec<i64> = (0..b * k).map(|_| rng.random_range(0..5)).collect();
    let time: Vec<i64> = (0..b * k).map(|i| (i % k) as i64).collect();
    let mask: Vec<bool> = (0..b * k).map(|i| i % k < k - 3).collect();
    (
        Input {
            observations: Tensor::from_data(TensorData::new(obs, [b, k, n]), device),
            returns_to_go: Tensor::from_data(TensorData::new(rtg, [b, k, 1]), device),
            actions: Tensor::from_data(TensorData::new(act, [b, k]), device),
            timesteps: Tensor::from_data(TensorData::new(time, [b, k]), device),
        },
        Tensor::from_data(TensorData::new(mask, [b, k]), device),
    )
}

/// Tune malloc as `dtzoo` does at start-up, unless `DTZOO_BENCH_GLIBC_DEFAULTS` is set
/// (to measure what the tuning buys).
fn allocator() {
    if std::env::var_os("DTZOO_BENCH_GLIBC_DEFAULTS").is_none() {
        dtzoo::allocator::tune_for_tensors();
    }
}

fn train_step(c: &mut Criterion) {
    allocator();
    let backends: Vec<Backend> = std::env::var("DTZOO_BENCH_BACKENDS")
        .unwrap_or_else(|_| "flex,tch".into())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .filter(|b: &Backend| b.compiled())
        .collect();
    let mut group = c.benchmark_group("train_step");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(3));
    for name in ["base", "small", "medium-heuristic"] {
        let v = Variant::find(Path::new("zoo/variants"), name).expect("a shipped variant");
        for &backend in &backends {
            let device = backend.device().expect("compiled").autodiff();
            let mut model = DecisionTransformer::new(&v.model, &device);
            let mut optim = AdamWConfig::new().init();
            let (input, mask) = batch(&v.model, v.batch_size, &device);
            group.throughput(Throughput::Elements(v.batch_size as u64));
            group.bench_function(
                BenchmarkId::new(format!("{name}/b{}", v.batch_size), backend.name()),
                |b| {
                    b.iter(|| {
                        let (loss, _) = model.loss(input.clone(), mask.clone());
                        let grads = GradientsParams::from_grads(loss.backward(), &model);
                        model = optim.step(1e-4, model.clone(), grads);
                        device.sync().expect("the device finishes");
                    })
                },
            );
            std::hint::black_box(model.num_params());
        }
    }
    group.finish();
}

/// f32 matrix products on flex: a square one, and the shape of `medium`'s widest layer
/// over a batch (64 chunks × 3 × 32 tokens, d = 128 → 4d), in FLOP/s.
fn matmul_peak(c: &mut Criterion) {
    allocator();
    let device = Device::flex();
    let mut group = c.benchmark_group("matmul_peak");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    for (m, k, n) in [(1024usize, 1024usize, 1024usize), (6144, 128, 512)] {
        let a = Tensor::<2>::ones([m, k], &device);
        let b = Tensor::<2>::ones([k, n], &device);
        group.throughput(Throughput::Elements((2 * m * k * n) as u64));
        group.bench_function(BenchmarkId::new("f32", format!("{m}x{k}x{n}")), |bench| {
            bench.iter(|| {
                let product = a.clone().matmul(b.clone());
                device.sync().expect("the device finishes");
                std::hint::black_box(product);
            })
        });
    }
    group.finish();
}

/// `DTZOO_BENCH_PROFILE=1`: where a `base` step's time goes on flex (forward, backward,
/// optimiser), and how it moves with heads, the encoder, layers and context.
fn profile(_: &mut Criterion) {
    if std::env::var("DTZOO_BENCH_PROFILE").is_err() {
        return;
    }
    allocator();
    let base = Variant::find(Path::new("zoo/variants"), "base")
        .expect("base")
        .model;
    let cases = [
        ("base", base.clone()),
        (
            "base, 1 head",
            ModelConfig {
                heads: 1,
                ..base.clone()
            },
        ),
        (
            "base, linear encoder",
            ModelConfig {
                encoder: dtzoo::model::Encoder::Linear,
                ..base.clone()
            },
        ),
        (
            "base, 3 layers",
            ModelConfig {
                layers: 3,
                ..base.clone()
            },
        ),
        (
            "base, K = 25",
            ModelConfig {
                context: 25,
                ..base.clone()
            },
        ),
    ];
    let device = Device::flex().autodiff();
    for (name, config) in cases {
        let mut model = DecisionTransformer::new(&config, &device);
        let mut optim = AdamWConfig::new().init();
        let (input, mask) = batch(&config, 32, &device);
        let (mut fwd, mut bwd, mut opt) = (0.0, 0.0, 0.0);
        let reps = 6;
        for rep in 0..reps + 1 {
            let t0 = std::time::Instant::now();
            let (loss, _) = model.loss(input.clone(), mask.clone());
            let _ = loss.clone().into_scalar::<f32>();
            let t1 = std::time::Instant::now();
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            device.sync().expect("sync");
            let t2 = std::time::Instant::now();
            model = optim.step(1e-4, model.clone(), grads);
            device.sync().expect("sync");
            let t3 = std::time::Instant::now();
            if rep > 0 {
                fwd += (t1 - t0).as_secs_f64();
                bwd += (t2 - t1).as_secs_f64();
                opt += (t3 - t2).as_secs_f64();
            }
        }
        let r = reps as f64 * 1e-3;
        eprintln!(
            "profile {name:<22} forward {:6.1} ms  backward {:6.1} ms  optimiser {:5.1} ms  = {:6.1} ms/step, {:5.1} samples/s",
            fwd / r,
            bwd / r,
            opt / r,
            (fwd + bwd + opt) / r,
            32.0 / ((fwd + bwd + opt) / reps as f64)
        );
    }
}

/// `DTZOO_BENCH_PROFILE=ops`: the attention's pieces at `base`'s shape (32 × 8 heads ×
/// 150 tokens × 16) on each backend, forward only.
fn ops(_: &mut Criterion) {
    if std::env::var("DTZOO_BENCH_PROFILE").as_deref() != Ok("ops") {
        return;
    }
    allocator();
    use burn::tensor::activation::softmax;
    use burn::tensor::module::attention;
    use burn::tensor::ops::AttentionModuleOptions;
    for backend in Backend::ALL
        .into_iter()
        .filter(|b| b.compiled() && *b != Backend::TchCuda && *b != Backend::Cuda)
    {
        let device = backend.device().expect("compiled");
        let q = Tensor::<4>::random(
            [32, 8, 150, 16],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let s = Tensor::<4>::random(
            [32, 8, 150, 150],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let mask = Tensor::<2, Bool>::tril_mask([150, 150], 0, &device)
            .unsqueeze::<4>()
            .expand([32, 8, 150, 150]);
        let lin_w = Tensor::<2>::random(
            [128, 384],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let x = Tensor::<3>::random(
            [32, 150, 128],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let time = |name: &str, f: &dyn Fn() -> f32| {
            f();
            let t = std::time::Instant::now();
            for _ in 0..5 {
                std::hint::black_box(f());
            }
            eprintln!(
                "ops {:<5} {name:<34} {:7.2} ms",
                backend.name(),
                t.elapsed().as_secs_f64() * 200.0
            );
        };
        let first = |t: Tensor<4>| t.slice([0..1, 0..1, 0..1, 0..1]).into_scalar::<f32>();
        time("q·kᵀ [32,8,150,16]x[..,16,150]", &|| {
            first(q.clone().matmul(q.clone().swap_dims(2, 3)))
        });
        time("scores·v [..,150,150]x[..,150,16]", &|| {
            first(s.clone().matmul(q.clone()))
        });
        time("softmax [32,8,150,150]", &|| first(softmax(s.clone(), 3)));
        time("exp [32,8,150,150]", &|| first(s.clone().exp()));
        time("mul_scalar [32,8,150,150]", &|| {
            first(s.clone().mul_scalar(0.25))
        });
        time("mask_fill (broadcast causal)", &|| {
            first(s.clone().mask_fill(mask.clone(), f32::NEG_INFINITY))
        });
        time("attention (fused, causal)", &|| {
            first(attention(
                q.clone(),
                q.clone(),
                q.clone(),
                None,
                None,
                AttentionModuleOptions {
                    is_causal: true,
                    ..Default::default()
                },
            ))
        });
        time("linear [4800,128]x[128,384]", &|| {
            x.clone()
                .matmul(lin_w.clone().unsqueeze())
                .slice([0..1, 0..1, 0..1])
                .into_scalar::<f32>()
        });
        time("permute+copy qkv [32,150,3,8,16]", &|| {
            first(
                x.clone()
                    .reshape([32, 150, 1, 8, 16])
                    .permute([2, 0, 3, 1, 4])
                    .reshape([32, 8, 150, 16])
                    + 1.0,
            )
        });
    }
}

/// `DTZOO_BENCH_PROFILE=attn`: forward and backward on flex, at `base`'s shape, of
/// burn's attention against dtzoo's fused one, of burn's GELU against dtzoo's, and of
/// burn's layer norm.
fn attn(_: &mut Criterion) {
    if std::env::var("DTZOO_BENCH_PROFILE").as_deref() != Ok("attn") {
        return;
    }
    allocator();
    use burn::tensor::module::attention;
    use burn::tensor::ops::AttentionModuleOptions;
    let device = Device::flex().autodiff();
    let normal = burn::tensor::Distribution::Normal(0.0, 1.0);
    let mk = || Tensor::<4>::random([32, 8, 150, 16], normal, &device).require_grad();
    let (q, k, v) = (mk(), mk(), mk());
    let x = Tensor::<2>::random([32 * 150, 512], normal, &device).require_grad();
    let time = |name: &str, f: &dyn Fn() -> f32| {
        f();
        let t = std::time::Instant::now();
        for _ in 0..5 {
            std::hint::black_box(f());
        }
        let ms = t.elapsed().as_secs_f64() * 200.0;
        eprintln!("attn {name:<36} {ms:7.2} ms forward + backward");
    };
    let grad4 = |y: Tensor<4>| {
        let g = y.sum().backward();
        q.grad(&g).map_or(0.0, |g| {
            g.slice([0..1, 0..1, 0..1, 0..1]).into_scalar::<f32>()
        })
    };
    let grad2 = |y: Tensor<2>| {
        let g = y.sum().backward();
        x.grad(&g)
            .map_or(0.0, |g| g.slice([0..1, 0..1]).into_scalar::<f32>())
    };
    let causal = AttentionModuleOptions {
        is_causal: true,
        ..Default::default()
    };
    time("burn attention() [32,8,150,16]", &|| {
        grad4(attention(
            q.clone(),
            k.clone(),
            v.clone(),
            None,
            None,
            causal,
        ))
    });
    // From the q/k/v projection to the heads' outputs, as a block runs it.
    let qkv = Tensor::<2>::random([32 * 150, 384], normal, &device).require_grad();
    let grad_qkv = |y: Tensor<2>| {
        let g = y.sum().backward();
        qkv.grad(&g)
            .map_or(0.0, |g| g.slice([0..1, 0..1]).into_scalar::<f32>())
    };
    time("burn: [4800,384] permuted, attention()", &|| {
        let parts = qkv
            .clone()
            .reshape([32, 150, 3, 8, 16])
            .permute([2, 0, 3, 1, 4]);
        let part = |i: usize| parts.clone().narrow(0, i, 1).reshape([32, 8, 150, 16]);
        let y = attention(part(0), part(1), part(2), None, None, causal);
        grad_qkv(y.swap_dims(1, 2).reshape([4800, 128]))
    });
    time("dtzoo: [4800,384] → [4800,128] fused", &|| {
        grad_qkv(dtzoo::model::causal_self_attention(qkv.clone(), 32, 8))
    });
    time("burn gelu [4800,512]", &|| {
        grad2(burn::tensor::activation::gelu(x.clone()))
    });
    time("dtzoo gelu [4800,512]", &|| {
        grad2(dtzoo::model::gelu(x.clone()))
    });
    let ln = burn::nn::LayerNormConfig::new(128).init(&device);
    let h = Tensor::<2>::random([32 * 150, 128], normal, &device).require_grad();
    time("burn layer norm [4800,128]", &|| {
        let g = ln.forward(h.clone()).sum().backward();
        h.grad(&g)
            .map_or(0.0, |g| g.slice([0..1, 0..1]).into_scalar::<f32>())
    });
}

criterion_group!(benches, train_step, matmul_peak, profile, ops, attn);
criterion_main!(benches);
