//! A study's files: `study.json` (everything, read back by [`Study::read`]) and `study.csv`, one
//! table per sweep separated by blank lines, written by the `csv` crate. Numbers are written as
//! `{:e}` (Rust's shortest round-tripping form, `inf` for an unbounded prediction), counts and
//! names as they are.

use std::path::{Path, PathBuf};

use csv::QuoteStyle;

use super::Study;
use springcut::{Error, IoOperation};

impl Study {
    /// Reads a `study.json` written by [`Study::write`].
    pub fn read(dir: &Path) -> Result<Self, Error> {
        let path = dir.join("study.json");
        let text = std::fs::read_to_string(&path).map_err(|source| Error::io(IoOperation::ReadStudy, &path, source))?;
        serde_json::from_str(&text).map_err(|e| Error::field("study.json", format!("{}: {e}", path.display())))
    }

    /// Writes `study.json` and `study.csv` (both sweeps, one table each, separated by a blank
    /// line) into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        let io = |path: PathBuf| move |source| Error::io(IoOperation::WriteStudy, &path, source);
        let json = serde_json::to_string_pretty(self).expect("plain data serialises");
        std::fs::write(dir.join("study.json"), json).map_err(io(dir.join("study.json")))?;
        std::fs::write(dir.join("study.csv"), self.csv()).map_err(io(dir.join("study.csv")))
    }

    /// The text of `study.csv`: the accuracy sweep, the stability sweep, the skipped runs (when
    /// there are any), the cut-resolution sweep and the elasticity cases, a blank line between
    /// two tables.
    fn csv(&self) -> Vec<u8> {
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
        let mut tables = vec![table(
            ["integrator", "dt", "substeps", "iterations", "error", "energy_drift", "seconds", "backend", "adapter"],
            self.points.iter().map(|p| {
                [
                    p.integrator.clone(),
                    format!("{:e}", p.dt),
                    p.substeps.to_string(),
                    p.iterations.to_string(),
                    opt(p.error),
                    opt(p.energy_drift),
                    format!("{:e}", p.seconds),
                    p.backend.clone(),
                    p.adapter.clone().unwrap_or_default(),
                ]
            }),
            QuoteStyle::Necessary,
        )];
        tables.push(table(
            ["integrator", "stiffness", "damping", "measured_dt", "predicted_dt"],
            self.stability.iter().map(|s| {
                [
                    s.integrator.clone(),
                    format!("{:e}", s.stiffness),
                    format!("{:e}", s.damping),
                    format!("{:e}", s.measured_dt),
                    format!("{:e}", s.predicted_dt),
                ]
            }),
            QuoteStyle::Necessary,
        ));
        if !self.skipped.is_empty() {
            // Each reason a quoted sentence, as the file has always had them.
            tables.push(table(["skipped"], self.skipped.iter().map(|why| [why.clone()]), QuoteStyle::Always));
        }
        tables.push(table(
            ["spacing", "particles", "pieces", "mass_error", "centroid_error", "surface_volume_error", "seconds"],
            self.cut_resolution.iter().map(|c| {
                [
                    format!("{:e}", c.spacing),
                    c.particles.to_string(),
                    c.pieces.to_string(),
                    format!("{:e}", c.mass_error),
                    format!("{:e}", c.centroid_error),
                    format!("{:e}", c.surface_volume_error),
                    format!("{:e}", c.seconds),
                ]
            }),
            QuoteStyle::Necessary,
        ));
        tables.push(table(
            [
                "case",
                "quantity",
                "poisson_ratio",
                "across",
                "spacing",
                "particles",
                "measured",
                "analytic",
                "error",
                "steps",
                "settled",
                "backend",
                "seconds",
            ],
            self.elasticity.iter().map(|e| {
                [
                    e.case.clone(),
                    e.quantity.clone(),
                    e.poisson_ratio.to_string(),
                    e.across.to_string(),
                    format!("{:e}", e.spacing),
                    e.particles.to_string(),
                    format!("{:e}", e.measured),
                    format!("{:e}", e.analytic),
                    format!("{:e}", e.error),
                    e.steps.to_string(),
                    e.settled.to_string(),
                    e.backend.clone(),
                    format!("{:e}", e.seconds),
                ]
            }),
            QuoteStyle::Necessary,
        ));
        tables.join(&b"\n"[..])
    }
}

/// One table of `study.csv`: its header and its rows, each field quoted as `quote` says (the
/// header only where a name needs it). Every row has the header's `N` fields.
fn table<const N: usize>(header: [&str; N], rows: impl IntoIterator<Item = [String; N]>, quote: QuoteStyle) -> Vec<u8> {
    // Writing into memory fails only on rows of unequal length, which `N` rules out.
    const INFALLIBLE: &str = "rows of one length written to memory";
    let mut head = csv::Writer::from_writer(Vec::new());
    head.write_record(header).expect(INFALLIBLE);
    let mut body = csv::WriterBuilder::new().quote_style(quote).from_writer(head.into_inner().expect(INFALLIBLE));
    for row in rows {
        body.write_record(&row).expect(INFALLIBLE);
    }
    body.into_inner().expect(INFALLIBLE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::{Point, StabilityPoint};

    /// The study shipped in `docs/study/` was written by the hand-made writer this one replaced:
    /// read back from its JSON, it writes the same CSV, line for line and field for field (a
    /// number to the last bit or two that serde_json's float parsing may differ by).
    #[test]
    fn the_shipped_study_writes_its_csv_unchanged() {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/study");
        let study = Study::read(&docs).unwrap();
        let shipped = std::fs::read_to_string(docs.join("study.csv")).unwrap();
        let written = String::from_utf8(study.csv()).unwrap();
        assert_eq!(written.lines().count(), shipped.lines().count());
        for (line, (a, b)) in written.lines().zip(shipped.lines()).enumerate() {
            assert_eq!(a.split(',').count(), b.split(',').count(), "line {line}: {a} / {b}");
            for (x, y) in a.split(',').zip(b.split(',')) {
                let near = match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(x), Ok(y)) => x == y || (x - y).abs() <= 1e-15 * x.abs().max(y.abs()),
                    _ => false,
                };
                assert!(x == y || near, "line {line}: {x} / {y}");
            }
        }
    }

    #[test]
    fn commas_and_quotes_are_quoted_not_lost() {
        let study = Study {
            points: vec![Point {
                integrator: "xpbd".into(),
                dt: 1e-3,
                substeps: 17,
                iterations: 4,
                error: None,
                energy_drift: Some(0.5),
                seconds: 2.0,
                backend: "gpu".into(),
                adapter: Some("llvmpipe (LLVM 20.1.2, 256 bits)".into()),
            }],
            stability: vec![StabilityPoint {
                integrator: "xpbd".into(),
                stiffness: 1e4,
                damping: 10.0,
                measured_dt: 1.0,
                predicted_dt: f64::INFINITY,
            }],
            skipped: vec!["a \"quoted\" word, and a comma".into(), "plain".into()],
            ..Default::default()
        };
        let csv = String::from_utf8(study.csv()).unwrap();
        assert!(csv.contains("\nxpbd,1e-3,17,4,,5e-1,2e0,gpu,\"llvmpipe (LLVM 20.1.2, 256 bits)\"\n"), "{csv}");
        assert!(csv.contains("\nxpbd,1e4,1e1,1e0,inf\n"), "{csv}");
        assert!(csv.contains("\nskipped\n\"a \"\"quoted\"\" word, and a comma\"\n\"plain\"\n\n"), "{csv}");
        // Read back by a CSV reader, the adapter is whole.
        let first = csv.split("\n\n").next().unwrap();
        let mut reader = csv::Reader::from_reader(first.as_bytes());
        let row = reader.records().next().unwrap().unwrap();
        assert_eq!(&row[8], "llvmpipe (LLVM 20.1.2, 256 bits)");
    }
}
