//! `tests.csv`: one row per test of every comparison (faithful ones first,
//! then the controls'), written by the csv crate from [`Row`].
//!
//! Numbers have 7 significant digits (plain decimals from 1e-4 to 1e9,
//! exponents outside); NaN and absent values are empty fields. Cost: linear
//! in the number of tests.

use super::super::compare::{Test, TestKind};
use super::super::result::SuiteResult;
use serde::{Serialize, Serializer};

/// The header, in column order (the fields of [`Row`]; written even when
/// there is no test).
const HEADER: [&str; 19] = [
    "comparison",
    "control",
    "kind",
    "observable",
    "at",
    "reference_mean",
    "reference_se",
    "candidate_mean",
    "candidate_se",
    "rel_diff",
    "z",
    "statistic",
    "p_value",
    "p_holm",
    "rejected",
    "ks_p",
    "sd_ratio",
    "df",
    "design_effect",
];

/// A number written with 7 significant digits (module docs).
#[derive(Clone, Copy)]
struct Sig7(f64);

impl Serialize for Sig7 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&sig7(self.0))
    }
}

/// 7 significant digits, trailing zeros dropped; empty for NaN.
fn sig7(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if (1e-4..1e9).contains(&x.abs()) {
        let digits = (6 - x.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.6e}")
    }
}

/// One row: a test of comparison `comparison`.
#[derive(Serialize)]
struct Row<'a> {
    comparison: &'a str,
    control: &'static str,
    kind: TestKind,
    observable: &'a str,
    at: u64,
    reference_mean: Sig7,
    reference_se: Sig7,
    candidate_mean: Sig7,
    candidate_se: Sig7,
    rel_diff: Sig7,
    z: Sig7,
    statistic: Sig7,
    p_value: Sig7,
    p_holm: Sig7,
    rejected: bool,
    ks_p: Option<Sig7>,
    sd_ratio: Option<Sig7>,
    df: Option<usize>,
    design_effect: Option<Sig7>,
}

impl<'a> Row<'a> {
    fn of(comparison: &'a str, control: &'static str, t: &'a Test) -> Self {
        Row {
            comparison,
            control,
            kind: t.kind,
            observable: t.observable,
            at: t.at,
            reference_mean: Sig7(t.reference_mean),
            reference_se: Sig7(t.reference_se),
            candidate_mean: Sig7(t.candidate_mean),
            candidate_se: Sig7(t.candidate_se),
            rel_diff: Sig7(t.rel_diff),
            z: Sig7(t.z),
            statistic: Sig7(t.statistic),
            p_value: Sig7(t.p_value),
            p_holm: Sig7(t.p_holm),
            rejected: t.rejected,
            ks_p: t.ks_p.map(Sig7),
            sd_ratio: t.sd_ratio.map(Sig7),
            df: t.df,
            design_effect: t.design_effect.map(Sig7),
        }
    }
}

/// Writes `rows` after the header.
fn write_rows<'a>(rows: impl Iterator<Item = Row<'a>>) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(HEADER).expect("writing to memory");
    for row in rows {
        w.serialize(row).expect("writing to memory");
    }
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("the rows are UTF-8")
}

/// `tests.csv`: one row per test of every comparison.
pub fn tests_csv(result: &SuiteResult) -> String {
    write_rows(
        result
            .comparisons
            .iter()
            .chain(&result.controls)
            .flat_map(|c| {
                let control = c.control.map_or("", |x| x.name());
                c.tests.iter().map(move |t| Row::of(&c.name, control, t))
            }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seven_significant_digits() {
        let cases = [
            (f64::NAN, ""),
            (0.0, "0"),
            (f64::INFINITY, "inf"),
            (88.13, "88.13"),
            (0.2212581234, "0.2212581"),
            (-0.6312617, "-0.6312617"),
            (1.0, "1"),
            (123456789.0, "123456789"),
            (2.5e-7, "2.500000e-7"),
            (3e12, "3.000000e12"),
        ];
        for (x, text) in cases {
            assert_eq!(sig7(x), text, "{x}");
        }
    }

    /// The header names the fields of [`Row`] in order; absent values and
    /// NaN are empty fields.
    #[test]
    fn header_is_the_row_fields() {
        let test = Test {
            kind: TestKind::SizeDistribution,
            observable: "cluster_size",
            at: 10,
            reference_mean: 2.0,
            reference_se: 0.1,
            candidate_mean: 2.5,
            candidate_se: 0.1,
            rel_diff: 0.2222222222,
            z: f64::NAN,
            statistic: 3.0,
            p_value: 0.5,
            p_holm: 1.0,
            rejected: false,
            ks_p: None,
            sd_ratio: None,
            df: Some(4),
            design_effect: Some(1.25),
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(Row::of("a: kmc vs sweep-random", "", &test))
            .unwrap();
        let derived = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let text = write_rows(std::iter::once(Row::of(
            "a: kmc vs sweep-random",
            "",
            &test,
        )));
        assert_eq!(derived, text);
        assert_eq!(
            text.lines().nth(1).unwrap(),
            "a: kmc vs sweep-random,,size_distribution,cluster_size,10,2,0.1,2.5,0.1,0.2222222,,3,0.5,1,false,,,4,1.25"
        );
        assert_eq!(write_rows(std::iter::empty()).lines().count(), 1);
    }
}
