//! Training-set files: native JSON (everything, read back by `train`), CSV (one row per sample:
//! factors then signals, header naming signal and time) and NumPy `.npz` (`factors.npy` n × 4,
//! `signals.npy` n × 897, `times_s.npy`, and `config.json`; also read back by `train`).

use anyhow::{Context, bail, ensure};
use pumpwatch_core::dataset::{Dataset, DatasetConfig};
use pumpwatch_core::params::Factors;
use std::io::{Read, Write};
use std::path::Path;

const FACTOR_COLUMNS: [&str; 4] = ["y_rslope", "y_bps", "y_bl", "y_bcp"];

/// Write `ds` in the format its extension names (.json, .csv, .npz).
pub fn write(path: &Path, ds: &Dataset) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    match extension(path)? {
        "json" => serde_json::to_writer(&mut out, ds)?,
        "csv" => write_csv(&mut out, ds)?,
        "npz" => write_npz(&mut out, ds)?,
        _ => unreachable!("extension() checked"),
    }
    out.flush()?;
    Ok(())
}

/// Read a dataset written by [`write`] as .json or .npz.
pub fn read(path: &Path) -> anyhow::Result<Dataset> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let ds = match extension(path)? {
        "json" => serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a PumpWatch dataset", path.display()))?,
        "npz" => read_npz(&bytes).with_context(|| format!("{}", path.display()))?,
        _ => bail!(
            "{}: train reads .json or .npz datasets (CSV is an export for other tools)",
            path.display()
        ),
    };
    // Both formats can be damaged or hand-edited: check shape and values before any use.
    ds.validate()
        .with_context(|| format!("{}: unusable dataset", path.display()))?;
    Ok(ds)
}

fn extension(path: &Path) -> anyhow::Result<&'static str> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => Ok("json"),
        Some("csv") => Ok("csv"),
        Some("npz") => Ok("npz"),
        _ => bail!(
            "{}: dataset files end in .json, .csv or .npz",
            path.display()
        ),
    }
}

fn factor_row(f: &Factors) -> [f64; 4] {
    [f.r_slope, f.beta_ps, f.beta_l, f.beta_cp]
}

fn write_csv(out: &mut impl Write, ds: &Dataset) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let header: Vec<String> = FACTOR_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(ds.column_names())
        .collect();
    w.write_record(&header)?;
    for i in 0..ds.len() {
        let row: Vec<String> = factor_row(&ds.factors[i])
            .iter()
            .chain(ds.row(i))
            .map(|v| format!("{v:e}"))
            .collect();
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// A little-endian f64 C-order `.npy` (format 1.0).
fn npy(shape: &[usize], data: impl Iterator<Item = f64>) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in data {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes
}

/// Parse a `.npy` written by [`npy`]: its shape and values.
fn parse_npy(bytes: &[u8], name: &str) -> anyhow::Result<(Vec<usize>, Vec<f64>)> {
    ensure!(
        bytes.len() >= 10 && &bytes[..6] == b"\x93NUMPY",
        "{name}: not a .npy array"
    );
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    ensure!(bytes.len() >= 10 + header_len, "{name}: truncated header");
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).context("header is not text")?;
    ensure!(
        header.contains("'descr': '<f8'") && header.contains("'fortran_order': False"),
        "{name}: expected little-endian f64 in C order, header {header}"
    );
    let shape_text = header
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .context("no shape")?;
    let shape: Vec<usize> = shape_text
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse())
        .collect::<Result<_, _>>()?;
    let body = &bytes[10 + header_len..];
    let count: usize = shape.iter().product();
    ensure!(
        body.len() == 8 * count,
        "{name}: {} data bytes for shape {shape:?}",
        body.len()
    );
    Ok((
        shape,
        body.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect(),
    ))
}

fn write_npz(out: &mut (impl Write + std::io::Seek), ds: &Dataset) -> anyhow::Result<()> {
    let mut zip = zip::ZipWriter::new(out);
    let options =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    let n = ds.len();
    zip.start_file("factors.npy", options)?;
    zip.write_all(&npy(&[n, 4], ds.factors.iter().flat_map(factor_row)))?;
    zip.start_file("signals.npy", options)?;
    zip.write_all(&npy(&[n, ds.row_len()], ds.signals.iter().copied()))?;
    zip.start_file("times_s.npy", options)?;
    let times = ds.config.grid.times_s();
    zip.write_all(&npy(&[times.len()], times.into_iter()))?;
    zip.start_file("config.json", options)?;
    zip.write_all(serde_json::to_string_pretty(&ds.config)?.as_bytes())?;
    zip.start_file("failures.json", options)?;
    zip.write_all(serde_json::to_string_pretty(&ds.failures)?.as_bytes())?;
    zip.finish()?;
    Ok(())
}

fn read_npz(bytes: &[u8]) -> anyhow::Result<Dataset> {
    let mut zip =
        zip::ZipArchive::new(std::io::Cursor::new(bytes)).context("not a zip (.npz) archive")?;
    let mut entry = |name: &str| -> anyhow::Result<Vec<u8>> {
        let mut f = zip
            .by_name(name)
            .with_context(|| format!("missing {name}"))?;
        let mut buf = Vec::new();
        f.read_to_end(&mut buf)?;
        Ok(buf)
    };
    let config: DatasetConfig =
        serde_json::from_slice(&entry("config.json")?).context("config.json")?;
    let failures = serde_json::from_slice(&entry("failures.json")?).context("failures.json")?;
    let (fshape, fvals) = parse_npy(&entry("factors.npy")?, "factors.npy")?;
    let (sshape, signals) = parse_npy(&entry("signals.npy")?, "signals.npy")?;
    ensure!(
        fshape.len() == 2 && fshape[1] == 4,
        "factors.npy has shape {fshape:?}, expected (n, 4)"
    );
    ensure!(
        sshape == [fshape[0], 3 * config.grid.len()],
        "signals.npy has shape {sshape:?}, expected ({}, {})",
        fshape[0],
        3 * config.grid.len()
    );
    let factors = fvals
        .chunks_exact(4)
        .map(|c| Factors {
            r_slope: c[0],
            beta_ps: c[1],
            beta_l: c[2],
            beta_cp: c[3],
        })
        .collect();
    Ok(Dataset {
        config,
        factors,
        signals,
        failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;

    #[test]
    fn npz_and_json_round_trip_and_csv_has_a_header() {
        let ds = pumpwatch_core::dataset::generate(
            &DatasetConfig {
                samples: 3,
                ..Default::default()
            },
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("pumpwatch-ds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for ext in ["npz", "json"] {
            let path = dir.join(format!("d.{ext}"));
            write(&path, &ds).unwrap();
            assert_eq!(read(&path).unwrap(), ds, "{ext}");
        }
        let csv_path = dir.join("d.csv");
        write(&csv_path, &ds).unwrap();
        let text = std::fs::read_to_string(&csv_path).unwrap();
        let header = text.lines().next().unwrap();
        assert!(
            header.starts_with("y_rslope,y_bps,y_bl,y_bcp,ps_pa@0.001338s"),
            "{}",
            &header[..80]
        );
        assert_eq!(text.lines().count(), 4);
        assert!(read(&csv_path).is_err());
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_damaged_json_dataset_is_an_error_naming_the_file() {
        let mut ds = pumpwatch_core::dataset::generate(
            &DatasetConfig {
                samples: 2,
                ..Default::default()
            },
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        ds.signals.truncate(ds.signals.len() - 10);
        let dir = std::env::temp_dir().join(format!("pumpwatch-ds-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("short.json");
        std::fs::write(&path, serde_json::to_vec(&ds).unwrap()).unwrap();
        let err = format!("{:#}", read(&path).unwrap_err());
        assert!(
            err.contains("short.json: unusable dataset: the dataset holds 1784 signal values"),
            "{err}"
        );
        std::fs::remove_dir_all(dir).ok();
    }
}
