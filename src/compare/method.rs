//! A method of `--methods`: strategy[:N]/sampler[/backend][+adaptive][+denoise], parsed and printed back
//! as the label of charts and CSVs.

use crate::accel::Backend;
use crate::choice::{parse_pick, Pick};
use crate::error::{Error, Result};
use crate::integrator::{Adaptive, Budget, Settings, Strategy, MAX_LIGHT_SAMPLES};
use crate::job::RenderJob;
use crate::sampling::SamplerKind;

/// One method of `--methods`: a strategy, a sampler (either may be `auto`), optionally a
/// backend, whether it samples adaptively and whether its image is denoised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Method {
    /// Light-gathering strategy.
    pub strategy: Pick<Strategy>,
    /// Under `mis`, light samples from the map's compensated distribution (false: its
    /// luminance, strategy label `mis-uncompensated`); see [`Settings::compensate`].
    pub compensate: bool,
    /// Light samples at the first hit (`strategy:N`, e.g. `mis:3`; see [`Settings::light_samples`]).
    pub light_samples: u32,
    /// Sample generator.
    pub sampler: Pick<SamplerKind>,
    /// Intersection backend; None is the first compiled.
    pub backend: Option<Backend>,
    /// `+adaptive`: renders with `--noise-threshold`, the budget being the cap or the time.
    pub adaptive: bool,
    /// `+denoise`: the same samples, the image denoised (cargo feature `denoise`) before it is
    /// measured; its seconds include the denoiser's.
    pub denoise: bool,
}

impl std::fmt::Display for Method {
    /// `strategy[:N]/sampler[/backend][+adaptive][+denoise]`, the label of charts and CSVs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.strategy == Pick::Fixed(Strategy::Mis) && !self.compensate {
            write!(f, "{UNCOMPENSATED}")?;
        } else {
            write!(f, "{}", self.strategy)?;
        }
        if self.light_samples != 1 {
            write!(f, ":{}", self.light_samples)?;
        }
        write!(f, "/{}", self.sampler)?;
        if let Some(b) = self.backend {
            write!(f, "/{b}")?;
        }
        if self.adaptive {
            write!(f, "+adaptive")?;
        }
        if self.denoise {
            write!(f, "+denoise")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for Method {
    type Err = Error;

    /// Parses `strategy[:N]/sampler[/backend][+adaptive][+denoise]`; the error says what is
    /// wrong (`+denoise` in a build without the feature names it).
    fn from_str(text: &str) -> Result<Self> {
        let text = text.trim();
        let (text, denoise) = match text.strip_suffix("+denoise") {
            Some(t) => (t, true),
            None => (text, false),
        };
        if denoise {
            crate::film::denoise::require()?;
        }
        let (text, adaptive) = match text.strip_suffix("+adaptive") {
            Some(t) => (t, true),
            None => (text, false),
        };
        let parts: Vec<&str> = text.split('/').map(str::trim).collect();
        if !(2..=3).contains(&parts.len()) || parts.iter().any(|p| p.is_empty()) {
            return Err(Error::input(
                "expected strategy[:N]/sampler[/backend][+adaptive][+denoise], e.g. mis/sobol, bsdf/random/obvhs, mis:3/sobol, mis/sobol+adaptive, mis/sobol+denoise or auto/auto",
            ));
        }
        let backend: Option<Backend> = parts.get(2).map(|b| b.parse()).transpose()?;
        if let Some(b) = backend {
            b.check_compiled()?;
        }
        let (name, light_samples) = match parts[0].split_once(':') {
            None => (parts[0], 1),
            Some((name, n)) => match n.trim().parse::<u32>() {
                Ok(n) if (1..=MAX_LIGHT_SAMPLES).contains(&n) => (name.trim(), n),
                _ => {
                    return Err(Error::input(format!(
                        "{}: the light samples after ':' must be a whole number from 1 to {MAX_LIGHT_SAMPLES}",
                        parts[0]
                    )))
                }
            },
        };
        let (strategy, compensate) = if name == UNCOMPENSATED {
            (Pick::Fixed(Strategy::Mis), false)
        } else {
            (parse_pick("strategy", name)?, true)
        };
        let sampler = parse_pick("sampler", parts[1])?;
        Ok(Method { strategy, compensate, light_samples, sampler, backend, adaptive, denoise })
    }
}

/// The strategy name of `mis` without MIS compensation in `--methods`.
const UNCOMPENSATED: &str = "mis-uncompensated";

/// `--methods`' item parser.
pub(super) fn parse_method(text: &str) -> Result<Method> {
    text.parse()
}

/// The job's settings for method `m` (auto standing for mis/sobol) at `budget` and `seed`,
/// adaptive to `threshold` when `m` is.
pub(super) fn settings_for(job: &RenderJob, m: &Method, budget: Budget, seed: u64, threshold: Option<f64>) -> Settings {
    let (strategy, sampler) = (m.strategy.or(Strategy::Mis), m.sampler.or(SamplerKind::Sobol));
    let adaptive = threshold.filter(|_| m.adaptive).map(|threshold| Adaptive { threshold });
    Settings {
        strategy,
        compensate: m.compensate,
        light_samples: m.light_samples,
        sampler,
        seed,
        spp: crate::job::strata(budget, sampler, adaptive.is_some()),
        adaptive,
        denoise_guides: m.denoise,
        ..job.settings.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_parse_auto_and_adaptive_and_print_back() {
        for text in ["mis/sobol", "auto/auto", "mis/sobol+adaptive", "bsdf/auto", "auto/random+adaptive"] {
            let m: Method = text.parse().expect(text);
            assert_eq!(m.to_string(), text);
        }
        let m: Method = "auto/auto".parse().expect("auto/auto");
        assert!(m.strategy.is_auto() && m.sampler.is_auto() && !m.adaptive);
        assert!("mis/sobol+adaptiv".parse::<Method>().is_err());
        assert!("auto".parse::<Method>().is_err());
    }

    #[test]
    fn denoise_is_the_last_suffix_and_needs_the_feature() {
        for text in ["mis/sobol+denoise", "mis/sobol+adaptive+denoise"] {
            match text.parse::<Method>() {
                Ok(m) => {
                    assert!(m.denoise && crate::film::denoise::available());
                    assert_eq!(m.to_string(), text);
                }
                Err(e) => {
                    assert!(!crate::film::denoise::available() && e.to_string().contains("denoise"), "{e}")
                }
            }
        }
        assert!("mis/sobol+denoise+adaptive".parse::<Method>().is_err());
        assert!(!"mis/sobol".parse::<Method>().expect("parse").denoise);
    }

    #[test]
    fn uncompensated_mis_is_a_method_of_its_own_and_round_trips() {
        let plain: Method = "mis-uncompensated/sobol".parse().expect("parse");
        assert_eq!(
            (plain.strategy, plain.compensate, plain.sampler),
            (Pick::Fixed(Strategy::Mis), false, Pick::Fixed(SamplerKind::Sobol))
        );
        assert_eq!(plain.to_string(), "mis-uncompensated/sobol");
        // A method names its backend only when this binary has that backend.
        #[cfg(feature = "obvhs")]
        assert_eq!(
            "mis-uncompensated/sobol/obvhs".parse::<Method>().expect("parse").to_string(),
            "mis-uncompensated/sobol/obvhs"
        );
        let mis: Method = "mis/sobol".parse().expect("parse");
        assert!(mis.compensate && mis != plain);
        assert_eq!(mis.to_string(), "mis/sobol");
        for text in ["env/random", "bsdf/halton", "mis-uncompensated/random+adaptive"] {
            let m: Method = text.parse().expect("parse");
            assert_eq!(m.to_string(), text);
        }
        assert!("mis-uncompensated".parse::<Method>().is_err());
    }

    #[test]
    fn light_samples_follow_the_strategy_and_round_trip() {
        let m: Method = "mis:3/sobol".parse().expect("parse");
        assert_eq!((m.strategy, m.light_samples), (Pick::Fixed(Strategy::Mis), 3));
        assert_ne!(m, "mis/sobol".parse::<Method>().expect("parse"));
        let with_backend = if cfg!(feature = "obvhs") { "env:2/random/obvhs" } else { "env:2/random" };
        for text in ["mis:3/sobol", with_backend, "mis-uncompensated:4/sobol+adaptive", "auto:2/auto"] {
            let m: Method = text.parse().expect(text);
            assert_eq!(m.to_string(), text);
        }
        // `:1` is the default, printed without it.
        assert_eq!("mis:1/sobol".parse::<Method>().expect("parse").to_string(), "mis/sobol");
        for bad in ["mis:0/sobol", "mis:65/sobol", "mis:x/sobol", "mis:/sobol"] {
            let e = bad.parse::<Method>().expect_err(bad).to_string();
            assert!(e.contains("light samples"), "{bad}: {e}");
        }
    }
}
