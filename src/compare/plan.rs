//! What a comparison is asked to measure, checked before anything is rendered: the methods,
//! the budgets (`--spp` or `--times`) and the seeds at each, and the crop of the image grid.

use super::method::Method;
use super::CompareArgs;
use crate::error::{Error, Result};

/// `--spp`'s item parser: a whole number ≥ 1.
pub(super) fn parse_spp(text: &str) -> Result<u32> {
    match text.trim().parse::<u32>() {
        Ok(n) if n > 0 => Ok(n),
        _ => Err(Error::input("need a whole number ≥ 1")),
    }
}

/// `--times`' item parser: a positive number of seconds.
pub(super) fn parse_seconds(text: &str) -> Result<f64> {
    match text.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        _ => Err(Error::input("need a positive number of seconds")),
    }
}

/// What a budget counts: samples per pixel or seconds of progressive rendering.
#[derive(Clone, Debug, PartialEq)]
pub enum Budgets {
    /// `--spp`: fixed sample counts.
    Spp(Vec<u32>),
    /// `--times`: seconds per render.
    Times(Vec<f64>),
}

impl Budgets {
    /// `"spp"` or `"seconds"`, the CSV's `budget_kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Budgets::Spp(_) => "spp",
            Budgets::Times(_) => "seconds",
        }
    }

    /// The budgets as numbers, ascending.
    pub fn values(&self) -> Vec<f64> {
        match self {
            Budgets::Spp(v) => v.iter().map(|&n| n as f64).collect(),
            Budgets::Times(v) => v.clone(),
        }
    }

    /// A budget for a label: `16 spp` or `0.5 s`.
    pub fn label(&self, value: f64) -> String {
        match self {
            Budgets::Spp(_) => format!("{value} spp"),
            Budgets::Times(_) => format!("{value} s"),
        }
    }
}

/// The budgets of `--spp` or `--times` (exactly one list): sorted, repeats removed.
pub fn budgets(spp: &[u32], times: &[f64]) -> Result<Budgets> {
    match (spp.is_empty(), times.is_empty()) {
        (false, false) => Err(Error::input("--spp and --times cannot be used together")),
        (true, true) => Err(Error::input("need a list of budgets: --spp 1,4,16,... or --times 0.5,1,2,...")),
        (false, true) => {
            let mut v = spp.to_vec();
            v.sort_unstable();
            v.dedup();
            Ok(Budgets::Spp(v))
        }
        (true, false) => {
            let mut v = times.to_vec();
            v.sort_by(f64::total_cmp);
            v.dedup();
            Ok(Budgets::Times(v))
        }
    }
}

/// Seeds rendered at `budget`: `k` in the lower half of the budget range (on a log scale, where
/// single images are noisiest and cheapest), one above it.
pub fn seeds_for(budget: f64, budgets: &[f64], k: u32) -> u32 {
    let lo = budgets.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = budgets.iter().copied().fold(0.0, f64::max);
    if budget <= (lo * hi).sqrt() * (1.0 + 1e-9) {
        k
    } else {
        1
    }
}

/// A crop rectangle (x, y, width, height) in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

impl Crop {
    /// `--crop X,Y,W,H` (inside a `width`×`height` image), or the default centred square.
    pub fn new(items: Option<&[u32]>, width: u32, height: u32) -> Result<Crop> {
        let Some(items) = items else {
            let side = (width.min(height) / 2).clamp(1, 48);
            return Ok(Crop { x: (width - side) / 2, y: (height - side) / 2, w: side, h: side });
        };
        match *items {
            [x, y, w, h]
                if w > 0
                    && h > 0
                    && x.checked_add(w).is_some_and(|r| r <= width)
                    && y.checked_add(h).is_some_and(|b| b <= height) =>
            {
                Ok(Crop { x, y, w, h })
            }
            _ => Err(Error::input(format!(
                "--crop {}: need X,Y,W,H of a non-empty rectangle inside {width}×{height}",
                items.iter().map(u32::to_string).collect::<Vec<_>>().join(",")
            ))),
        }
    }
}

/// What `compare` was asked, checked before anything is rendered.
pub(super) struct Plan {
    pub(super) methods: Vec<Method>,
    pub(super) budgets: Budgets,
    pub(super) crop: Crop,
}

impl Plan {
    /// Everything that can be wrong with the arguments, found before any file is read.
    pub(super) fn new(args: &CompareArgs) -> Result<Self> {
        if args.methods.is_empty() {
            return Err(Error::input("need --methods LIST, e.g. --methods mis/sobol,bsdf/sobol,env/sobol"));
        }
        for (i, m) in args.methods.iter().enumerate() {
            if args.methods[..i].contains(m) {
                return Err(Error::input(format!("--methods: '{m}' is listed twice")));
            }
        }
        let budgets = budgets(&args.spp, &args.times)?;
        if args.seeds == 0 {
            return Err(Error::input("--seeds 0: need at least one seed"));
        }
        if args.reference_spp == Some(0) {
            return Err(Error::input("--reference-spp 0: need at least one sample per pixel"));
        }
        let t = args.noise_threshold;
        if !(t.is_finite() && t > 0.0 && t <= 1.0) {
            return Err(Error::input(format!("--noise-threshold {t}: need a relative error in (0, 1]")));
        }
        if !(args.target_error.is_finite() && args.target_error > 0.0) {
            return Err(Error::input(format!("--target-error {}: need a positive relative MSE", args.target_error)));
        }
        let crop = Crop::new(args.crop.as_deref(), args.image.width, args.image.height)?;
        Ok(Plan { methods: args.methods.clone(), budgets, crop })
    }
}
