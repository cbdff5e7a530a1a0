//! The observables, ensemble, fit, plot and snapshot commands end to end,
//! through the `cellagg` binary, with small systems (L = 40, 160 cells).

mod common;
use common::Scratch;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SMALL: [&str; 6] = ["--set", "L=40", "--set", "n0=160", "--t-max", "300"];

fn cellagg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cellagg"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(args: &[&str]) -> Output {
    let out = cellagg(args);
    assert!(
        out.status.success(),
        "cellagg {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A fresh folder for one test, removed when the test passes.
fn temp_dir(name: &str) -> Scratch {
    Scratch::new("observables", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir`, by path relative to it, with its bytes.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.insert(
                    path.strip_prefix(dir).unwrap().to_path_buf(),
                    fs::read(&path).unwrap(),
                );
            }
        }
    }
    out
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let headers = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
        .collect();
    (headers, rows)
}

/// Width and height of a PNG, after decoding all of it.
fn png_size(path: &Path) -> (u32, u32) {
    let file = std::io::BufReader::new(fs::File::open(path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(buf.iter().any(|&b| b != 255), "{} is blank", path.display());
    (info.width, info.height)
}

#[test]
fn run_writes_observables_sizes_tables_and_snapshots() {
    let dir = temp_dir("run");
    let mut args = vec![
        "run",
        "-q",
        "--out",
        s(&dir),
        "--snapshots",
        "0,150,300",
        "--clusters-at",
        "150,300",
    ];
    args.extend(SMALL);
    ok(&args);

    let (headers, rows) = read_csv(&dir.join("timeseries.csv"));
    for column in [
        "t",
        "clusters",
        "largest",
        "energy",
        "moves",
        "rolls",
        "area_perimeter",
        "area_gyration",
        "bonds",
        "bonds_normalized",
        "fractal_dimension",
        "spanning",
        "aggregates",
        "fractal_dimension_se",
        "fractal_dimension_clusters",
        "perimeter",
        "radius_gyration",
        "d_mr",
        "area_perimeter_all",
        "bonds_normalized_all",
    ] {
        assert!(
            headers.iter().any(|h| h == column),
            "timeseries.csv lacks {column}"
        );
    }
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    // Sample times are log:20 (with 0 and t_max), not the snapshot times.
    let times: Vec<u64> = rows.iter().map(|r| r[col("t")].parse().unwrap()).collect();
    assert_eq!(times[0], 0);
    assert_eq!(*times.last().unwrap(), 300);
    assert!(!times.contains(&150), "snapshot stops must not add samples");
    // No column of the validation suite's controls in a user's run.
    assert!(!headers.iter().any(|h| h == "disconnected"));

    // sizes.csv: the histogram at every sample time accounts for all cells
    // and all clusters.
    let (h, size_rows) = read_csv(&dir.join("sizes.csv"));
    assert_eq!(h, ["t", "size", "count"]);
    for (row, &t) in rows.iter().zip(&times) {
        let at: Vec<(u64, u64)> = size_rows
            .iter()
            .filter(|r| r[0].parse::<u64>().unwrap() == t)
            .map(|r| (r[1].parse().unwrap(), r[2].parse().unwrap()))
            .collect();
        assert_eq!(at.iter().map(|(n, k)| n * k).sum::<u64>(), 160, "t = {t}");
        let clusters: u64 = row[col("clusters")].parse().unwrap();
        assert_eq!(at.iter().map(|(_, k)| k).sum::<u64>(), clusters, "t = {t}");
    }

    // The per-cluster tables: at t = 150 (not a sample time) and at t = 300,
    // one row per cluster.
    let (_, at150) = read_csv(&dir.join("clusters-150.csv"));
    assert_eq!(
        at150
            .iter()
            .map(|r| r[1].parse::<u64>().unwrap())
            .sum::<u64>(),
        160
    );
    let (h, table) = read_csv(&dir.join("clusters-300.csv"));
    assert_eq!(h[..4], ["id", "size", "aggregate", "mobile"]);
    assert!(h.iter().any(|c| c == "centroid_x") && h.iter().any(|c| c == "d_mr"));
    let last = rows.last().unwrap();
    assert_eq!(table.len().to_string(), last[col("clusters")]);
    let cells: u64 = table.iter().map(|r| r[1].parse::<u64>().unwrap()).sum();
    assert_eq!(cells, 160);

    // Snapshots: L * 4 pixels wide (wider when the title needs it), plus a
    // 36-pixel title strip.
    for t in [0, 150, 300] {
        let (w, h) = png_size(&dir.join(format!("snapshot-{t}.png")));
        assert!((160..200).contains(&w) && h == 196, "{w} x {h}");
    }

    // Times after t_max are a usage error (exit code 2).
    let mut bad = vec!["run", "-q", "--out", s(&dir), "--snapshots", "301"];
    bad.extend(SMALL);
    assert_eq!(cellagg(&bad).status.code(), Some(2));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ensemble_is_identical_for_any_thread_count_then_fits_and_plots() {
    let root = temp_dir("ensemble");
    let (one, two) = (root.join("t1"), root.join("t2"));
    for (dir, threads) in [(&one, "1"), (&two, "2")] {
        let mut args = vec![
            "ensemble",
            "-q",
            "--replicas",
            "4",
            "--threads",
            threads,
            "--out",
            s(dir),
        ];
        args.extend(SMALL);
        ok(&args);
    }
    let (a, b) = (files(&one), files(&two));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (path, bytes) in &a {
        assert!(
            bytes == &b[path],
            "{} differs between 1 and 2 threads",
            path.display()
        );
    }
    for k in 0..4 {
        let replica = Path::new("replicas").join(format!("replica-{k:04}"));
        assert!(a.contains_key(&replica.join("timeseries.csv")));
        assert!(a.contains_key(&replica.join("sizes.csv")));
    }

    // ensemble.csv: mean and standard error of every column, counts of the
    // columns that can be undefined, and the number of replicas.
    let (headers, rows) = read_csv(&one.join("ensemble.csv"));
    assert_eq!(headers[0], "t");
    for c in [
        "clusters_mean",
        "clusters_se",
        "area_perimeter_mean",
        "area_perimeter_se",
        "area_perimeter_n",
        "spanning_mean",
    ] {
        assert!(headers.iter().any(|h| h == c), "ensemble.csv lacks {c}");
    }
    assert_eq!(headers.last().unwrap(), "replicas");
    assert!(rows.iter().all(|r| r.last().unwrap() == "4"));
    // The mean of N at the last time is the mean of the replicas' last N.
    let col = headers.iter().position(|h| h == "clusters_mean").unwrap();
    let mean: f64 = rows.last().unwrap()[col].parse().unwrap();
    let last_n: Vec<f64> = (0..4)
        .map(|k| {
            let (h, r) = read_csv(
                &one.join("replicas")
                    .join(format!("replica-{k:04}"))
                    .join("timeseries.csv"),
            );
            let c = h.iter().position(|h| h == "clusters").unwrap();
            r.last().unwrap()[c].parse().unwrap()
        })
        .collect();
    assert!((mean - last_n.iter().sum::<f64>() / 4.0).abs() < 1e-9);
    let (h, _) = read_csv(&one.join("sizes.csv"));
    assert_eq!(h, ["t", "size", "count_mean", "count_se"]);

    // fit: fit.json and theory.csv.
    let out = ok(&["fit", s(&one)]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("K = "));
    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(one.join("fit.json")).unwrap()).unwrap();
    assert!(report["k"]["k"].as_f64().unwrap() > 0.0);
    assert!(report["k"]["window"].is_array());
    let (h, theory) = read_csv(&one.join("theory.csv"));
    assert_eq!(
        h,
        [
            "t",
            "clusters",
            "clusters_plateau",
            "area_perimeter",
            "area_perimeter_eq3",
            "area_gyration",
            "area_gyration_eq3"
        ]
    );
    assert!(theory.len() > 50);

    // plot: the ensemble (with its theory) overlaid with one replica.
    let figs = root.join("figs");
    let replica = one.join("replicas").join("replica-0000");
    ok(&[
        "plot",
        s(&one),
        s(&replica),
        "--out",
        s(&figs),
        "--labels",
        "ensemble,replica 0",
    ]);
    // Compactness has two panels side by side; the D figure a line of notes.
    for (name, size) in [
        ("clusters", (1000, 700)),
        ("area", (1000, 700)),
        ("compactness", (1400, 700)),
        ("fractal_dimension", (1000, 731)),
    ] {
        assert_eq!(png_size(&figs.join(format!("{name}.png"))), size, "{name}");
        let svg = fs::read_to_string(figs.join(format!("{name}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg")
                && svg.contains(&format!("width=\"{}\"", size.0))
                && svg.trim_end().ends_with("</svg>")
        );
        assert!(svg.contains("replica 0"), "{name}.svg lacks the legend");
    }
    // Default output folder: DIR/figures.
    ok(&["plot", s(&replica)]);
    assert!(replica.join("figures").join("clusters.png").is_file());
    // One label for two folders is a usage error.
    assert_eq!(
        cellagg(&["plot", s(&one), s(&replica), "--labels", "a"])
            .status
            .code(),
        Some(2)
    );
    fs::remove_dir_all(&root).unwrap();
}

#[test]
fn resume_continues_sizes_and_snapshots_and_checkpoints_can_be_pictured() {
    let root = temp_dir("resume");
    let (whole, first, rest) = (root.join("whole"), root.join("first"), root.join("rest"));
    let small = |t_max: &'static str| ["--set", "L=40", "--set", "n0=160", "--t-max", t_max];
    let mut args = vec!["run", "-q", "--out", s(&whole), "--snapshots", "400"];
    args.extend(small("500"));
    ok(&args);
    let mut args = vec!["run", "-q", "--out", s(&first)];
    args.extend(small("300"));
    ok(&args);
    let ckpt = first.join("checkpoint.ckpt");
    ok(&[
        "resume",
        "-q",
        s(&ckpt),
        "--t-max",
        "500",
        "--out",
        s(&rest),
        "--snapshots",
        "400",
    ]);
    // The continuation is exact: the same rows, the same picture.
    for name in ["timeseries.csv", "sizes.csv", "snapshot-400.png"] {
        assert!(
            fs::read(whole.join(name)).unwrap() == fs::read(rest.join(name)).unwrap(),
            "{name} differs after resume"
        );
    }
    // Records at or before the checkpoint's time are refused.
    assert_eq!(
        cellagg(&[
            "resume",
            "-q",
            s(&ckpt),
            "--out",
            s(&rest),
            "--snapshots",
            "200"
        ])
        .status
        .code(),
        Some(2)
    );
    // A checkpoint pictured on its own, with its per-cluster table.
    let pics = root.join("pics");
    ok(&["snapshot", s(&ckpt), "--out", s(&pics), "--clusters"]);
    let (w, h) = png_size(&pics.join("snapshot-300.png"));
    assert!((160..200).contains(&w) && h == 196, "{w} x {h}");
    let (_, table) = read_csv(&pics.join("clusters-300.csv"));
    assert_eq!(
        table
            .iter()
            .map(|r| r[1].parse::<u64>().unwrap())
            .sum::<u64>(),
        160
    );
    // An explicit scale is kept; one too large is refused, naming the
    // valid range (L = 40: at most 16384 / 40 = 409 pixels per site).
    let scaled = root.join("scaled");
    ok(&["snapshot", s(&ckpt), "--out", s(&scaled), "--scale", "9"]);
    assert_eq!(png_size(&scaled.join("snapshot-300.png")), (360, 396));
    let out = cellagg(&["snapshot", s(&ckpt), "--out", s(&scaled), "--scale", "410"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--scale 410") && err.contains("1..=409"),
        "{err}"
    );
    fs::remove_dir_all(&root).unwrap();
}
