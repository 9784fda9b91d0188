//! Large logs (tens of thousands of rows, over 64 kB): the reader's short way (row shapes, the
//! compact time column and its counted median step, the sampled bracket) reads what the csv
//! crate and the full path read, to the bit, or fails with the same error at the same place.

use pumpwatch_log::{ReadOptions, read_log, read_log_csv_only};

const ROWS: usize = 20_000;

/// One row: the time as written, then three channels from `i`.
fn row(time: &str, i: usize, delim: char, comma: bool) -> String {
    let ps = format!("{:.2}", 470.0 + (i * 7919 % 2600) as f64 * 1.01);
    let pcp = format!("{:.2}", 280.0 + (i * 104_729 % 97) as f64 * 0.37);
    let phi = format!("{:.4}", 9.5 + (i * 31 % 17) as f64 * 0.0625 - 0.5);
    let fields = [time.to_owned(), ps, pcp, phi];
    let fields: Vec<String> = if comma {
        fields.iter().map(|f| f.replace('.', ",")).collect()
    } else {
        fields.into()
    };
    fields.join(&delim.to_string())
}

fn file(header: &str, times: &[String], delim: char, comma: bool, ending: &str) -> String {
    let mut text = format!(
        "# rig\nSerial: X\n{}{ending}",
        header.replace(',', &delim.to_string())
    );
    for (i, t) in times.iter().enumerate() {
        text += &row(t, i, delim, comma);
        text += ending;
    }
    text
}

fn same(name: &str, text: &str, options: &ReadOptions) {
    assert!(text.len() > 1 << 16, "{name}: {} bytes", text.len());
    let a = read_log("big.csv", text.as_bytes(), options);
    let b = read_log_csv_only("big.csv", text.as_bytes(), options);
    let (a, b) = (format!("{a:?}"), format!("{b:?}"));
    if a != b {
        let at = a
            .bytes()
            .zip(b.bytes())
            .position(|(x, y)| x != y)
            .unwrap_or(0);
        let from = at.saturating_sub(200);
        panic!(
            "{name}: the short way and the csv crate differ at {at}:\n  short way: {}\n  csv only:  {}",
            a.get(from..(at + 300).min(a.len())).unwrap_or(""),
            b.get(from..(at + 300).min(b.len())).unwrap_or("")
        );
    }
}

/// Times `t0 + i·dt` as `{:.decimals$}`.
fn uniform(t0: f64, dt: f64, decimals: usize) -> Vec<String> {
    (0..ROWS)
        .map(|i| format!("{:.decimals$}", t0 + i as f64 * dt))
        .collect()
}

#[test]
fn large_logs_read_the_short_way_as_by_the_csv_crate() {
    let options = ReadOptions::default();
    let header = "Time [s],Ps [psi],Pcp [psi],Swash angle [deg]";
    let mut cases: Vec<(&str, Vec<String>)> = vec![
        ("six decimals", uniform(0.0, 1e-4, 6)),
        ("from 100 s (nine digits)", uniform(100.0, 1e-4, 6)),
        ("from 99 999 s (eleven digits)", uniform(99_999.0, 1e-4, 6)),
        ("through zero", uniform(-1.0, 1e-4, 6)),
        ("few decimals (on the grid)", uniform(0.0, 1.0 / 3000.0, 4)),
        ("nine decimals", uniform(0.0, 1e-4, 9)),
    ];
    // A negative zero between the negative times and the positive ones.
    let mut zero = uniform(-1.0, 1e-4, 6);
    let at = zero.iter().position(|t| t == "0.000000").unwrap();
    zero[at] = "-0.000000".into();
    cases.push(("a negative zero", zero));
    // Jitter of 20 %: resampled.
    let mut t = 0.0;
    let jitter: Vec<String> = (0..ROWS)
        .map(|i| {
            t += 1e-3 * (0.8 + (i * 7919 % 400) as f64 * 1e-3);
            format!("{t:.6}")
        })
        .collect();
    cases.push(("jitter", jitter));
    // A gap: refused, at its line.
    let mut gap = uniform(0.0, 1e-4, 6);
    for t in gap.iter_mut().skip(15_000) {
        let v: f64 = t.parse().unwrap();
        *t = format!("{:.6}", v + 0.01);
    }
    cases.push(("a gap", gap));
    // Event marks: a row that repeats the previous row's time, now and then.
    let mut marks = uniform(0.0, 1e-4, 6);
    for i in (500..ROWS).step_by(997) {
        marks[i] = marks[i - 1].clone();
    }
    cases.push(("event marks", marks));
    // A jump of digits too large for a step (a pause shorter than a gap is not possible at a
    // uniform rate, so: a rate that halves, then the median of the steps changes).
    let mut rates = uniform(0.0, 1e-4, 6);
    for (i, t) in rates.iter_mut().enumerate().skip(ROWS / 2) {
        *t = format!(
            "{:.6}",
            (ROWS / 2) as f64 * 1e-4 + (i - ROWS / 2) as f64 * 2e-4
        );
    }
    cases.push(("the rate halves", rates));
    // Numbers that are not plain decimals now and then.
    let mut odd = uniform(0.0, 1e-4, 6);
    for i in (100..ROWS).step_by(1009) {
        odd[i] = format!("{:e}", i as f64 * 1e-4);
    }
    cases.push(("exponents now and then", odd));

    for (name, times) in &cases {
        for (delim, comma, ending) in [(',', false, "\n"), (';', true, "\r\n"), ('\t', false, "\r")]
        {
            let text = file(header, times, delim, comma, ending);
            same(&format!("{name} {delim:?} {ending:?}"), &text, &options);
        }
    }
}

#[test]
fn large_logs_in_other_units_and_blocks_read_as_by_the_csv_crate() {
    // Milliseconds.
    let header = "Time [ms],Ps [bar],Pcp [bar],phi (rad)";
    let text = file(header, &uniform(0.0, 0.1, 3), ',', false, "\n");
    same("milliseconds", &text, &ReadOptions::default());

    // No time column: the rate from the preamble.
    let mut text = "Sample rate: 10000 Hz\nPs [psi],Pcp [psi],Swash angle [deg]\n".to_owned();
    for i in 0..ROWS {
        let r = row("0", i, ',', false);
        text += r.split_once(',').unwrap().1;
        text += "\n";
    }
    same("no time column", &text, &ReadOptions::default());

    // The clock starting again: two blocks, each read.
    let header = "Time [s],Ps [psi],Pcp [psi],Swash angle [deg]";
    let mut times = uniform(0.0, 1e-4, 6);
    times.extend(uniform(0.0, 1e-4, 6));
    let text = file(header, &times, ',', false, "\n");
    same("two blocks, none chosen", &text, &ReadOptions::default());
    for block in [1, 2] {
        let options = ReadOptions {
            block: Some(block),
            ..ReadOptions::default()
        };
        same(&format!("two blocks, block {block}"), &text, &options);
    }
}
