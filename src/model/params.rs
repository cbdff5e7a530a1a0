//! Parameters of the model (docs/model.md's parameter table), their
//! validation, and how they are read: defaults, then a TOML file, then
//! `--set key=value`.
//!
//! Everything is parsed once here into typed values; the core never matches on
//! a string. A value outside its valid range is an error that names the
//! parameter, the value and the range: nothing is clamped.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Meaning of "1st/2nd/3rd neighbours" in the energy (docs/model.md M3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum Neighbourhood {
    /// Chebyshev distance 1, 2, 3 (8, 16, 24 sites).
    Rings,
    /// Euclidean distance 1, sqrt(2), 2 (4, 4, 4 sites).
    Shells,
}

/// Lattice edges (docs/model.md M1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum Boundary {
    /// A torus.
    Periodic,
    /// Sites outside the lattice do not exist.
    Walls,
}

/// Initial placement (docs/model.md M2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Deposition {
    /// n0 distinct sites uniformly at random; touching cells are bound.
    Uniform,
    /// Sequential placement rejecting sites that touch a placed cell.
    NonTouching,
}

/// Visiting order inside a sweep (docs/model.md M5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum Order {
    /// Cells in random order; a cluster acts at its first examined cell.
    Cells,
    /// Clusters present at the sweep's start, in random order.
    Clusters,
    /// Random sequential updates with replacement (the jump chain of M8).
    Random,
}

/// Critical size n_c: clusters with n >= n_c never translate (the rule
/// itself is [`super::rates::mobile`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CriticalSize {
    /// A finite n_c >= 1.
    Finite(u64),
    /// No critical size: every cluster may translate.
    Infinite,
}

impl fmt::Display for CriticalSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CriticalSize::Finite(n) => write!(f, "{n}"),
            CriticalSize::Infinite => write!(f, "inf"),
        }
    }
}

impl Serialize for CriticalSize {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            CriticalSize::Finite(n) => s.serialize_u64(*n),
            CriticalSize::Infinite => s.serialize_str("inf"),
        }
    }
}

impl<'de> Deserialize<'de> for CriticalSize {
    /// Accepts an integer >= 1, or `"inf"` (also TOML's bare `inf`).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        const EXPECTED: &str = "an integer >= 1 or \"inf\"";
        fn bad<E: serde::de::Error>(v: impl fmt::Display) -> E {
            E::custom(format!("n_c = {v} is out of range: must be {EXPECTED}"))
        }
        impl serde::de::Visitor<'_> for Visitor {
            type Value = CriticalSize;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(EXPECTED)
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<CriticalSize, E> {
                if v >= 1 {
                    Ok(CriticalSize::Finite(v as u64))
                } else {
                    Err(bad(v))
                }
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<CriticalSize, E> {
                if v >= 1 {
                    Ok(CriticalSize::Finite(v))
                } else {
                    Err(bad(v))
                }
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<CriticalSize, E> {
                if v == f64::INFINITY {
                    Ok(CriticalSize::Infinite)
                } else {
                    // `{v:?}` keeps the decimal point: `n_c = 10.0`, not `10`.
                    Err(bad(format!("{v:?}")))
                }
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<CriticalSize, E> {
                if v == "inf" {
                    Ok(CriticalSize::Infinite)
                } else {
                    Err(bad(format!("{v:?}")))
                }
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// Largest `t_max`: 2^53, so that every whole sweep time is exact as an
/// `f64` (the engines' clocks).
pub const MAX_T_MAX: u64 = 1 << 53;

/// Largest lattice side: L*L sites must fit in 31 bits (site indices are
/// `u32`, with room for one flag bit).
pub const MAX_L: usize = 46340;

/// Reads a seed: any `u64`, as an integer, or as a string of decimal digits
/// for seeds of 2^63 and above, which TOML integers (signed 64-bit) cannot
/// hold: `seed = "18446744073709551615"` in a file, or a bare
/// `--set seed=18446744073709551615` (an out-of-range TOML integer is taken
/// as a string).
mod seed {
    use serde::{Deserializer, de};
    use std::fmt;

    struct Visitor;

    const EXPECTED: &str = "an integer 0 <= seed <= 18446744073709551615 (2^64 - 1)";

    impl de::Visitor<'_> for Visitor {
        type Value = u64;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(EXPECTED)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
            Ok(v)
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
            u64::try_from(v)
                .map_err(|_| E::custom(format!("seed = {v} is out of range: {EXPECTED}")))
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<u64, E> {
            v.parse()
                .map_err(|_| E::custom(format!("seed = {v:?} is out of range: {EXPECTED}")))
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        d.deserialize_any(Visitor)
    }
}

/// Every parameter of docs/model.md's table, validated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Lattice side (L >= 7).
    #[serde(rename = "L")]
    pub l: usize,
    /// Cells deposited (1 <= n0 <= L*L).
    pub n0: usize,
    /// Motility constant in P_m(n) = mu/n (0 <= mu <= 1).
    pub mu: f64,
    /// Rolling coefficient in P_r(n) = beta*n (beta >= 0).
    pub beta: f64,
    /// Critical size.
    pub n_c: CriticalSize,
    /// Binding weights (eps1, eps2, eps3), finite.
    pub eps: [f64; 3],
    /// Energy neighbourhood (M3).
    pub neighbourhood: Neighbourhood,
    /// Lattice edges (M1).
    pub boundary: Boundary,
    /// Initial placement (M2).
    pub deposition: Deposition,
    /// Visiting order of the sweep engine (M5).
    pub order: Order,
    /// RNG seed (any `u64`; see `seed` for seeds of 2^63 and above in
    /// TOML).
    #[serde(deserialize_with = "seed::deserialize")]
    pub seed: u64,
    /// Simulated time in sweeps (> 0).
    pub t_max: u64,
    /// Smallest cluster used in fractal-dimension fits (M9, >= 2). When a
    /// TOML file, `--set` or the builder leaves it out, it follows `n_c`
    /// ([`default_n_min`]); [`Params::default`] has n_c = 10, so 10.
    pub n_min: usize,
}

/// The `n_min` that goes with a critical size when none is given
/// (docs/model.md M9): `n_c` when finite (at least 2, the smallest cluster
/// with a radius of gyration), else 10.
pub fn default_n_min(n_c: CriticalSize) -> usize {
    match n_c {
        CriticalSize::Finite(nc) => usize::try_from(nc).unwrap_or(usize::MAX).max(2),
        CriticalSize::Infinite => 10,
    }
}

impl Default for Params {
    /// The paper's Fig. 3 run.
    fn default() -> Self {
        Params {
            l: 200,
            n0: 2000,
            mu: 1.0,
            beta: 0.05,
            n_c: CriticalSize::Finite(10),
            eps: [3.0, 2.0, 1.0],
            neighbourhood: Neighbourhood::Rings,
            boundary: Boundary::Periodic,
            deposition: Deposition::Uniform,
            order: Order::Cells,
            seed: 1,
            t_max: 4000,
            n_min: default_n_min(CriticalSize::Finite(10)),
        }
    }
}

/// Why a parameter set was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParamError {
    /// A value outside its valid range.
    #[error("{name} = {value} is out of range: {valid}")]
    OutOfRange {
        /// Parameter name as in docs/model.md.
        name: &'static str,
        /// The value given.
        value: String,
        /// The valid range, in words.
        valid: String,
    },
    /// The TOML text (file or `--set`) could not be read as parameters.
    #[error("{source_name}: {message}")]
    Parse {
        /// Where the text came from (a file path or `--set k=v`).
        source_name: String,
        /// The parser's message (names unknown keys and bad types).
        message: String,
    },
    /// A `--set` argument without `=`.
    #[error("--set {0:?}: expected key=value")]
    SetSyntax(String),
}

fn out_of_range(
    name: &'static str,
    value: impl fmt::Display,
    valid: impl Into<String>,
) -> ParamError {
    ParamError::OutOfRange {
        name,
        value: value.to_string(),
        valid: valid.into(),
    }
}

/// Words Rust's type names in a deserialisation message for users.
fn in_words(message: &str) -> String {
    message
        .replace("expected usize", "expected a non-negative integer")
        .replace("expected u64", "expected a non-negative integer")
        .replace("expected f64", "expected a number")
}

impl Params {
    /// Checks every range of docs/model.md's table.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.l < 7 {
            return Err(out_of_range("L", self.l, "L >= 7"));
        }
        if self.l > MAX_L {
            return Err(out_of_range(
                "L",
                self.l,
                format!("L <= {MAX_L} (L*L must fit in 31 bits)"),
            ));
        }
        let sites = self.l * self.l;
        if self.n0 < 1 {
            return Err(out_of_range("n0", self.n0, "n0 >= 1"));
        }
        if self.n0 > sites {
            return Err(ParamError::OutOfRange {
                name: "n0",
                value: self.n0.to_string(),
                valid: format!("n0 <= L*L = {sites} (exceeds L*L)"),
            });
        }
        if !(0.0..=1.0).contains(&self.mu) {
            return Err(out_of_range("mu", self.mu, "0 <= mu <= 1"));
        }
        if !(self.beta >= 0.0 && self.beta.is_finite()) {
            return Err(out_of_range("beta", self.beta, "beta >= 0 and finite"));
        }
        for (i, e) in self.eps.iter().enumerate() {
            if !e.is_finite() {
                return Err(out_of_range(["eps[1]", "eps[2]", "eps[3]"][i], e, "finite"));
            }
        }
        if self.t_max == 0 {
            return Err(out_of_range("t_max", self.t_max, "t_max > 0"));
        }
        if self.t_max > MAX_T_MAX {
            return Err(out_of_range(
                "t_max",
                self.t_max,
                format!("t_max <= 2^53 = {MAX_T_MAX} (times must be exact in f64)"),
            ));
        }
        if self.n_min < 2 {
            return Err(out_of_range("n_min", self.n_min, "n_min >= 2"));
        }
        Ok(())
    }

    /// Builds parameters from an optional TOML text (`(name, text)`) and
    /// `--set key=value` overrides (later wins), then validates them.
    ///
    /// `--set` values are TOML values; a bare word such as `walls` is taken
    /// as a string, so `--set boundary=walls` works without quotes.
    pub fn from_sources(file: Option<(&str, &str)>, sets: &[String]) -> Result<Params, ParamError> {
        Params::read_sources(file, sets)?.validated()
    }

    /// [`Params::from_sources`] without the range checks, for callers that
    /// override typed values before validating (command-line flags win over
    /// `--set`).
    pub fn read_sources(file: Option<(&str, &str)>, sets: &[String]) -> Result<Params, ParamError> {
        let mut table = toml::Table::new();
        if let Some((name, text)) = file {
            table = text.parse::<toml::Table>().map_err(|e| ParamError::Parse {
                source_name: name.to_string(),
                message: e.to_string(),
            })?;
        }
        for set in sets {
            let (key, value) = set
                .split_once('=')
                .ok_or_else(|| ParamError::SetSyntax(set.clone()))?;
            let key = key.trim();
            let value = value.trim();
            let parsed = format!("v = {value}")
                .parse::<toml::Table>()
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(value.to_string()));
            table.insert(key.to_string(), parsed);
        }
        let source_name = match file {
            Some((name, _)) if sets.is_empty() => name.to_string(),
            Some((name, _)) => format!("{name} with --set"),
            None => "--set".to_string(),
        };
        serde_path_to_error::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e: serde_path_to_error::Error<toml::de::Error>| {
                let key = e.path().iter().next().map(|k| k.to_string());
                let inner = e.into_inner();
                let message = in_words(inner.message());
                // Range errors of the value itself (n_c) already name it.
                let message = match key.as_deref().and_then(|k| table.get(k).map(|v| (k, v))) {
                    Some((k, v)) if !message.contains("out of range") => {
                        format!("{k} = {v}: {message}")
                    }
                    _ => message,
                };
                ParamError::Parse {
                    source_name,
                    message,
                }
            })
            .map(|mut params: Params| {
                if !table.contains_key("n_min") {
                    params.n_min = default_n_min(params.n_c);
                }
                params
            })
    }

    /// These parameters, if every range holds.
    pub fn validated(self) -> Result<Params, ParamError> {
        self.validate()?;
        Ok(self)
    }

    /// The same parameters with another `t_max` (validated): how `resume`
    /// extends or shortens a run.
    pub fn with_t_max(&self, t_max: u64) -> Result<Params, ParamError> {
        Params {
            t_max,
            ..self.clone()
        }
        .validated()
    }

    /// A builder starting from the defaults (the paper's Fig. 3 run).
    pub fn builder() -> ParamsBuilder {
        ParamsBuilder(Params::default(), None)
    }

    /// Number of lattice sites, L*L.
    pub fn sites(&self) -> usize {
        self.l * self.l
    }

    /// Area density n0 / L^2.
    pub fn density(&self) -> f64 {
        self.n0 as f64 / self.sites() as f64
    }
}

/// Typed construction of [`Params`]: start from the defaults, set what
/// differs, and [`ParamsBuilder::build`] validates.
///
/// ```
/// use cellagg::model::params::{Boundary, CriticalSize, Params};
///
/// let p = Params::builder()
///     .l(40)
///     .n0(60)
///     .beta(0.005)
///     .n_c(CriticalSize::Infinite)
///     .boundary(Boundary::Walls)
///     .build()?;
/// assert_eq!(p.sites(), 1600);
/// assert!(Params::builder().n0(0).build().is_err());
/// # Ok::<(), cellagg::model::params::ParamError>(())
/// ```
///
/// `n_min` follows `n_c` ([`default_n_min`]) unless it is set.
#[derive(Clone, Debug)]
pub struct ParamsBuilder(Params, Option<usize>);

macro_rules! setters {
    ($($(#[doc = $doc:literal])* $name:ident: $ty:ty;)*) => {
        impl ParamsBuilder {
            $(
                $(#[doc = $doc])*
                pub fn $name(mut self, value: $ty) -> Self {
                    self.0.$name = value;
                    self
                }
            )*
        }
    };
}

setters! {
    /// Lattice side `L`.
    l: usize;
    /// Cells deposited.
    n0: usize;
    /// Motility constant.
    mu: f64;
    /// Rolling coefficient.
    beta: f64;
    /// Critical size.
    n_c: CriticalSize;
    /// Binding weights (eps1, eps2, eps3).
    eps: [f64; 3];
    /// Energy neighbourhood (M3).
    neighbourhood: Neighbourhood;
    /// Lattice edges (M1).
    boundary: Boundary;
    /// Initial placement (M2).
    deposition: Deposition;
    /// Visiting order of the sweep engine (M5).
    order: Order;
    /// RNG seed.
    seed: u64;
    /// Simulated time in sweeps.
    t_max: u64;
}

impl ParamsBuilder {
    /// Smallest cluster used in fractal-dimension fits (default: follows
    /// `n_c`).
    pub fn n_min(mut self, value: usize) -> Self {
        self.1 = Some(value);
        self
    }

    /// The parameters, validated.
    pub fn build(self) -> Result<Params, ParamError> {
        let ParamsBuilder(mut params, n_min) = self;
        params.n_min = n_min.unwrap_or_else(|| default_n_min(params.n_c));
        params.validated()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_fig3_run_and_valid() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!((p.l, p.n0, p.t_max), (200, 2000, 4000));
        assert_eq!(p.eps, [3.0, 2.0, 1.0]);
    }

    #[test]
    fn n_min_follows_n_c_unless_given() {
        let p = Params::from_sources(None, &["n_c=30".into()]).unwrap();
        assert_eq!(p.n_min, 30);
        let p = Params::from_sources(None, &["n_c=inf".into()]).unwrap();
        assert_eq!(p.n_min, 10);
        let p = Params::from_sources(None, &["n_c=1".into()]).unwrap();
        assert_eq!(p.n_min, 2);
        let p = Params::from_sources(Some(("f.toml", "n_c = 20")), &["n_min=5".into()]).unwrap();
        assert_eq!((p.n_c, p.n_min), (CriticalSize::Finite(20), 5));
        assert_eq!(Params::from_sources(None, &[]).unwrap().n_min, 10);
        let p = Params::builder()
            .n_c(CriticalSize::Finite(20))
            .build()
            .unwrap();
        assert_eq!(p.n_min, 20);
        let p = Params::builder()
            .n_min(4)
            .n_c(CriticalSize::Finite(20))
            .build()
            .unwrap();
        assert_eq!(p.n_min, 4);
    }

    #[test]
    fn set_overrides_file_and_bare_words_are_strings() {
        let p = Params::from_sources(
            Some(("f.toml", "L = 50\nn0 = 100\nboundary = \"periodic\"")),
            &["boundary=walls".into(), "n0=10".into(), "n_c=inf".into()],
        )
        .unwrap();
        assert_eq!(p.l, 50);
        assert_eq!(p.n0, 10);
        assert_eq!(p.boundary, Boundary::Walls);
        assert_eq!(p.n_c, CriticalSize::Infinite);
        let p = Params::from_sources(Some(("f.toml", "n_c = \"inf\"")), &[]).unwrap();
        assert_eq!(p.n_c, CriticalSize::Infinite);
        let p = Params::from_sources(None, &["n_c=\"inf\"".into()]).unwrap();
        assert_eq!(p.n_c, CriticalSize::Infinite);
    }

    #[test]
    fn every_u64_seed_is_read() {
        for (sets, want) in [
            (vec!["seed=0"], 0),
            (vec!["seed=9223372036854775808"], 1 << 63),
            (vec!["seed=18446744073709551615"], u64::MAX),
            (vec!["seed=\"18446744073709551615\""], u64::MAX),
        ] {
            let sets: Vec<String> = sets.into_iter().map(String::from).collect();
            assert_eq!(Params::from_sources(None, &sets).unwrap().seed, want);
        }
        let p = Params::from_sources(Some(("f.toml", "seed = \"9223372036854775809\"")), &[]);
        assert_eq!(p.unwrap().seed, (1 << 63) + 1);
        for bad in ["seed=18446744073709551616", "seed=-1", "seed=seven"] {
            let e = Params::from_sources(None, &[bad.into()])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("seed = ") && e.contains("2^64 - 1"),
                "{bad}: {e}"
            );
            assert!(!e.contains("invalid type"), "{bad}: {e}");
        }
        // Round trip through JSON (run.json, checkpoints).
        let p = Params {
            seed: u64::MAX,
            ..Params::default()
        };
        let back: Params = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back.seed, u64::MAX);
    }

    #[test]
    fn errors_name_parameter_value_and_range() {
        let e = Params::from_sources(None, &["n0=50000".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "n0 = 50000 is out of range: n0 <= L*L = 40000 (exceeds L*L)"
        );
        let e = Params::from_sources(None, &["mu=1.5".into()]).unwrap_err();
        assert!(e.to_string().contains("mu = 1.5"), "{e}");
        let e = Params::from_sources(None, &["colour=3".into()]).unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        let e = Params::from_sources(None, &["n_c=0".into()]).unwrap_err();
        assert!(e.to_string().contains("n_c = 0"), "{e}");
        let e = Params::from_sources(None, &["n_c=many".into()]).unwrap_err();
        assert!(e.to_string().contains("n_c = \"many\""), "{e}");
        let e = Params::from_sources(None, &["n_c=2.5".into()]).unwrap_err();
        assert!(e.to_string().contains("n_c = 2.5"), "{e}");
        let e = Params::from_sources(None, &["n_c=10.0".into()]).unwrap_err();
        assert!(e.to_string().contains("n_c = 10.0 is out of range"), "{e}");
        let e = Params::from_sources(None, &[format!("L={}", MAX_L + 1)]).unwrap_err();
        assert!(e.to_string().contains("L <= 46340"), "{e}");
        Params::from_sources(None, &[format!("L={MAX_L}")]).unwrap();
        assert!(Params::from_sources(None, &["L".into()]).is_err());
    }
}
