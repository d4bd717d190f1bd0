//! Files a user opens: `summary.json`, `history.csv`, VTK PolyData (`.vtp`), and the
//! figures ([`plot`] draws them, [`figures`] makes the optimum's).
//!
//! A run's folder is a transaction ([`run_dir::RunDir`]): written privately, then moved
//! into place whole. A single file is written to a unique temporary name and renamed
//! ([`write_atomic`]).

pub mod figures;
pub mod plot;
pub mod run_dir;

use crate::core::solver::Scalar;
use crate::core::solver::Simulation;
use crate::core::vec3::Vec3;
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` through a temporary file of this process's own in the same
/// folder, so a reader sees the old file or the new one, never part of one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().map_or_else(|| "file".into(), |s| s.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.{}-{n}.partial", std::process::id()));
    let written = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// The history as CSV: one row per step.
pub fn history_csv<T: Scalar>(sim: &Simulation<T>) -> Result<Vec<u8>, csv::Error> {
    let period = sim.params().period_s();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["step", "t_s", "t_over_T", "flap_deg", "CL", "CT", "CP", "CP_force", "CP_pressure", "KS_chords"])?;
    let c = sim.params().wing.root_chord_m;
    for s in sim.history() {
        w.write_record(&[
            s.step.to_string(),
            format!("{:.9e}", s.t_s),
            format!("{:.6}", s.t_s / period),
            format!("{:.6}", s.flap_rad.to_degrees()),
            format!("{:.9e}", s.cl.value()),
            format!("{:.9e}", s.ct.value()),
            format!("{:.9e}", s.cp.value()),
            format!("{:.9e}", s.cp_force.value()),
            format!("{:.9e}", s.cp_pressure.value()),
            format!("{:.9e}", s.ks_m.value() / c),
        ])?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// A quad lattice as VTK XML PolyData with one cell array.
pub fn lattice_vtp<T: Scalar>(corners: &[Vec3<T>], cols: usize, cells: &[(&str, &[T])]) -> Vec<u8> {
    let rows = corners.len().checked_div(cols).unwrap_or(0);
    let quads = rows.saturating_sub(1) * cols.saturating_sub(1);
    let mut s = Vec::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<PolyData>"
    );
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{}\" NumberOfPolys=\"{quads}\">", corners.len());
    let _ = writeln!(s, "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">");
    for p in corners {
        let v = p.value();
        let _ = writeln!(s, "{:.9e} {:.9e} {:.9e}", v[0], v[1], v[2]);
    }
    let _ =
        writeln!(s, "</DataArray></Points>\n<Polys><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for r in 0..rows.saturating_sub(1) {
        for j in 0..cols - 1 {
            let a = r * cols + j;
            let _ = writeln!(s, "{} {} {} {}", a, a + 1, a + cols + 1, a + cols);
        }
    }
    let _ = writeln!(s, "</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    for k in 1..=quads {
        let _ = write!(s, "{} ", 4 * k);
    }
    let _ = writeln!(s, "\n</DataArray></Polys>\n<CellData>");
    for (name, values) in cells {
        let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">");
        for v in values.iter() {
            let _ = write!(s, "{:.9e} ", v.value());
        }
        let _ = writeln!(s, "\n</DataArray>");
    }
    let _ = writeln!(s, "</CellData>\n</Piece>\n</PolyData>\n</VTKFile>");
    s
}

/// A progress bar on stderr when it is a terminal, hidden otherwise.
pub fn progress(len: u64, what: &str) -> indicatif::ProgressBar {
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed} {prefix}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// The efficiency as the window and the headless frames write it: "—" with the
/// reason where it means nothing (no thrust, or no power put in).
pub fn efficiency_text(ct: f64, cp: f64, efficiency: f64) -> String {
    // NaN counts as neither: the efficiency is then not a number either.
    if ct.is_nan() || ct <= 0.0 {
        "— (no thrust: CT ≤ 0)".into()
    } else if cp.is_nan() || cp <= 0.0 {
        "— (no power in: CP ≤ 0)".into()
    } else {
        crate::core::sanity::Shown(efficiency).to_string()
    }
}
