//! Which burn backend runs the model: flex (pure Rust, always compiled), LibTorch
//! (`--features tch`) or CUDA (`--features cuda`).

use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// burn-flex on the CPU.
    #[default]
    Flex,
    /// LibTorch on the CPU.
    Tch,
    /// LibTorch on CUDA device 0.
    TchCuda,
    /// burn's CubeCL CUDA backend, device 0.
    Cuda,
}

impl Backend {
    pub const ALL: [Backend; 4] = [Backend::Flex, Backend::Tch, Backend::TchCuda, Backend::Cuda];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Flex => "flex",
            Backend::Tch => "tch",
            Backend::TchCuda => "tch-cuda",
            Backend::Cuda => "cuda",
        }
    }

    /// Whether this binary was built with it.
    pub fn compiled(self) -> bool {
        match self {
            Backend::Flex => true,
            Backend::Tch | Backend::TchCuda => cfg!(feature = "tch"),
            Backend::Cuda => cfg!(feature = "cuda"),
        }
    }

    /// The device (without autodiff), or why this binary cannot give it.
    pub fn device(self) -> Result<Device, String> {
        if !self.compiled() {
            let feature = if self == Backend::Cuda { "cuda" } else { "tch" };
            return Err(format!(
                "backend {} is not compiled in: build with `--features {feature}`",
                self.name()
            ));
        }
        Ok(match self {
            Backend::Flex => Device::flex(),
            #[cfg(feature = "tch")]
            #[allow(deprecated)]
            Backend::Tch => Device::libtorch(),
            #[cfg(feature = "tch")]
            #[allow(deprecated)]
            Backend::TchCuda => Device::libtorch_cuda(0usize),
            #[cfg(feature = "cuda")]
            Backend::Cuda => Device::cuda(0usize),
            #[allow(unreachable_patterns)]
            _ => unreachable!("checked by compiled()"),
        })
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Backend, String> {
        Backend::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Backend::ALL.iter().map(|b| b.name()).collect();
                format!("unknown backend `{s}` (one of {})", names.join(", "))
            })
    }
}
