//! The import rules `ARCHITECTURE.md` states, checked on the sources: which room (a top-level
//! module of `server/src` or `core/src`) may use which, and no cycle between rooms.
//!
//! It reads the `crate::` paths of every file (the `use` lines and paths written out in code;
//! comments are skipped), so a new import that breaks a rule fails here with its file and line.
//! The breaks that exist today are listed in [`KNOWN_BREAKS`] and [`KNOWN_CYCLES`]: each is
//! debt to pay (issue 30), and a listed break that is gone fails the test too, so the lists
//! only shrink.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One crate's rooms and, per room, the rooms it uses with where (file:line).
type Graph = BTreeMap<String, BTreeMap<String, Vec<String>>>;

/// A rule: rooms of `crate_dir` that must not use `forbidden`, and why.
struct Rule {
    crate_dir: &'static str,
    /// The rooms the rule binds; `&["*"]`: every room but those in `except`.
    rooms: &'static [&'static str],
    except: &'static [&'static str],
    forbidden: &'static [&'static str],
    why: &'static str,
}

const RULES: &[Rule] = &[
    Rule {
        crate_dir: "server/src",
        rooms: &["*"],
        except: &["startup", "routes"],
        forbidden: &["routes"],
        why: "only `startup` wires the HTTP layer; what routes share with jobs and the demo \
              lives below them (pipeline, fleet, alerts, a services room)",
    },
    Rule {
        crate_dir: "server/src",
        rooms: &["*"],
        except: &["startup"],
        forbidden: &["startup"],
        why: "the binary's entry points use the rooms, never the other way round",
    },
    Rule {
        crate_dir: "server/src",
        rooms: &["db", "domain"],
        except: &[],
        forbidden: &[
            "routes", "jobs", "alerts", "fleet", "pipeline", "demo", "state", "auth", "config",
            "queue",
        ],
        why: "a table's queries and the domain's types know nothing of the service above them",
    },
    Rule {
        crate_dir: "server/src",
        rooms: &["jobs", "alerts", "fleet", "pipeline", "services"],
        except: &[],
        forbidden: &["demo"],
        why: "the demo fleet is seeded through the service, never the other way round",
    },
    Rule {
        crate_dir: "core/src",
        rooms: &["params", "model", "steady", "signal"],
        except: &[],
        forbidden: &[
            "estimator",
            "assessment",
            "dataset",
            "rig",
            "second_rig",
            "trial",
            "analysis",
            "fleet",
        ],
        why: "the model and the signal maths know nothing of the estimators built on them",
    },
];

/// Breaks of [`RULES`] that exist today: (crate, room, the room it should not use).
const KNOWN_BREAKS: &[(&str, &str, &str)] = &[];

/// Cycles between rooms that exist today, each a set of rooms that all reach each other.
const KNOWN_CYCLES: &[(&str, &[&str])] = &[];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf()
}

/// The rooms of a crate: its top-level modules (a folder or a file), but `lib` and `main`.
fn rooms(src: &Path) -> BTreeSet<String> {
    std::fs::read_dir(src)
        .unwrap_or_else(|e| panic!("{}: {e}", src.display()))
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let room = name.strip_suffix(".rs").unwrap_or(&name).to_owned();
            (!matches!(room.as_str(), "lib" | "main")).then_some(room)
        })
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The text with comments blanked (newlines kept, so offsets keep their lines).
fn without_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        let code = match line.find("//") {
            // A `//` inside a string literal ("http://…") is rare in these rooms; a quote
            // before it keeps the line.
            Some(at) if !line[..at].contains('"') => &line[..at],
            _ => line,
        };
        out.push_str(code);
        if !code.ends_with('\n') && line.ends_with('\n') {
            out.push('\n');
        }
    }
    out
}

/// The first identifier of each top-level item of a `{…}` group starting at `text[0]`.
fn group_heads(text: &str) -> Vec<(usize, String)> {
    let mut heads = Vec::new();
    let (mut depth, mut at_item) = (0_i32, true);
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            '{' => {
                depth += 1;
                at_item = depth == 1;
            }
            '}' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => at_item = true,
            c if at_item && depth == 1 && (c.is_alphabetic() || c == '_') => {
                let mut ident = c.to_string();
                while let Some((_, n)) = chars
                    .peek()
                    .copied()
                    .filter(|(_, n)| n.is_alphanumeric() || *n == '_')
                {
                    ident.push(n);
                    chars.next();
                }
                heads.push((i, ident));
                at_item = false;
            }
            _ => {}
        }
    }
    heads
}

/// Every room `text` names after `crate::`, with its byte offset.
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (at, _) in text.match_indices("crate::") {
        // `pumpwatch_crate::` or `$crate::` are not this crate.
        if text[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let rest = &text[at + "crate::".len()..];
        if rest.starts_with('{') {
            let base = at + "crate::".len();
            found.extend(group_heads(rest).into_iter().map(|(i, h)| (base + i, h)));
        } else {
            let ident: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !ident.is_empty() {
                found.push((at, ident));
            }
        }
    }
    found
}

fn graph(crate_dir: &str) -> Graph {
    let src = root().join(crate_dir);
    let rooms = rooms(&src);
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut graph: Graph = rooms.iter().map(|r| (r.clone(), BTreeMap::new())).collect();
    for file in files {
        let rel = file.strip_prefix(&src).expect("under src");
        let first = rel
            .components()
            .next()
            .expect("a path")
            .as_os_str()
            .to_string_lossy();
        let room = first.strip_suffix(".rs").unwrap_or(&first).to_owned();
        if !rooms.contains(&room) {
            continue;
        }
        let text = without_comments(&std::fs::read_to_string(&file).expect("a readable source"));
        for (at, used) in crate_paths(&text) {
            if used != room && rooms.contains(&used) {
                let line = text[..at].matches('\n').count() + 1;
                let place = format!("{crate_dir}/{}:{line}", rel.display());
                graph
                    .get_mut(&room)
                    .expect("a room")
                    .entry(used)
                    .or_default()
                    .push(place);
            }
        }
    }
    graph
}

/// The breaks of `rules` in `graph`: (room, used, where, why).
fn breaks(crate_dir: &str, graph: &Graph) -> Vec<(String, String, Vec<String>, &'static str)> {
    let mut out = Vec::new();
    for rule in RULES.iter().filter(|r| r.crate_dir == crate_dir) {
        for (room, uses) in graph {
            let bound = (rule.rooms == ["*"] || rule.rooms.contains(&room.as_str()))
                && !rule.except.contains(&room.as_str());
            if !bound {
                continue;
            }
            for (used, places) in uses {
                if rule.forbidden == ["*"] || rule.forbidden.contains(&used.as_str()) {
                    out.push((room.clone(), used.clone(), places.clone(), rule.why));
                }
            }
        }
    }
    out.sort();
    out.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
    out
}

/// The sets of two or more rooms that all reach each other.
fn cycles(graph: &Graph) -> Vec<BTreeSet<String>> {
    let names: Vec<&String> = graph.keys().collect();
    let index: BTreeMap<&String, usize> = names.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    let n = names.len();
    let mut reach = vec![vec![false; n]; n];
    for (room, uses) in graph {
        for used in uses.keys() {
            reach[index[room]][index[used]] = true;
        }
    }
    // Warshall: row k does not change in step k, so a copy of it serves the whole step.
    for k in 0..n {
        let via_k = reach[k].clone();
        for row in reach.iter_mut().filter(|row| row[k]) {
            for (cell, &through) in row.iter_mut().zip(&via_k) {
                *cell |= through;
            }
        }
    }
    let mut seen = vec![false; n];
    let mut out = Vec::new();
    for i in 0..n {
        if seen[i] {
            continue;
        }
        let set: BTreeSet<String> = (0..n)
            .filter(|&j| j == i || (reach[i][j] && reach[j][i]))
            .inspect(|&j| seen[j] = true)
            .map(|j| names[j].clone())
            .collect();
        if set.len() > 1 {
            out.push(set);
        }
    }
    out
}

fn check(crate_dir: &str) -> Vec<String> {
    let graph = graph(crate_dir);
    let mut problems = Vec::new();
    let found = breaks(crate_dir, &graph);
    for (room, used, places, why) in &found {
        let known = KNOWN_BREAKS.contains(&(crate_dir, room.as_str(), used.as_str()));
        if !known {
            problems.push(format!(
                "{crate_dir}: `{room}` uses `{used}` ({}): {why}",
                places.join(", ")
            ));
        }
    }
    for (dir, room, used) in KNOWN_BREAKS.iter().filter(|k| k.0 == crate_dir) {
        if !found.iter().any(|f| f.0 == *room && f.1 == *used) {
            problems.push(format!(
                "{dir}: `{room}` no longer uses `{used}`: take it off KNOWN_BREAKS"
            ));
        }
    }
    let cycles = cycles(&graph);
    let known: Vec<BTreeSet<String>> = KNOWN_CYCLES
        .iter()
        .filter(|k| k.0 == crate_dir)
        .map(|k| k.1.iter().map(|s| (*s).to_owned()).collect())
        .collect();
    for cycle in &cycles {
        if !known.contains(cycle) {
            let rooms: Vec<&str> = cycle.iter().map(String::as_str).collect();
            let edges: Vec<String> = cycle
                .iter()
                .flat_map(|a| {
                    let uses = &graph[a];
                    cycle
                        .iter()
                        .filter_map(move |b| uses.get(b).map(|p| format!("{a} → {b} ({})", p[0])))
                })
                .collect();
            problems.push(format!(
                "{crate_dir}: a cycle between rooms {}: {}",
                rooms.join(", "),
                edges.join("; ")
            ));
        }
    }
    for k in &known {
        if !cycles.contains(k) {
            let rooms: Vec<&str> = k.iter().map(String::as_str).collect();
            problems.push(format!(
                "{crate_dir}: the cycle {} is gone or changed: update KNOWN_CYCLES",
                rooms.join(", ")
            ));
        }
    }
    problems
}

#[test]
fn the_rooms_keep_their_import_rules() {
    let problems: Vec<String> = ["server/src", "core/src"]
        .into_iter()
        .flat_map(check)
        .collect();
    assert!(problems.is_empty(), "\n{}\n", problems.join("\n"));
}

#[test]
fn a_use_group_names_each_room_it_takes() {
    let text = "use crate::{db, error::ApiError, routes::{a, b}};\nlet x = crate::fleet::f();";
    let rooms: Vec<String> = crate_paths(text).into_iter().map(|(_, r)| r).collect();
    assert_eq!(rooms, ["db", "error", "routes", "fleet"]);
    assert!(
        crate_paths("$crate::x; // crate::y")
            .iter()
            .all(|(_, r)| r != "x")
    );
}

#[test]
fn cycles_are_found_as_sets() {
    let mut graph = Graph::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")] {
        graph.entry(a.into()).or_default().insert(b.into(), vec![]);
        graph.entry(b.into()).or_default();
    }
    let found = cycles(&graph);
    assert_eq!(found.len(), 1);
    assert_eq!(found[0], ["a", "b", "c"].map(String::from).into());
}

/// The longest a function of `server/src` or `frontend/src` may be, in lines (issue 30): past
/// it, a report is one function per table and a page one component per part.
const MAX_FUNCTION_LINES: usize = 150;

/// The functions of a rustfmt-formatted file longer than `max` lines: (first line, name,
/// lines). A function runs from its `fn` line to the first line at its indentation that is its
/// closing brace; a declaration without a body (ending in `;`) is none.
fn long_functions(text: &str, max: usize) -> Vec<(usize, String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let code = line.trim_start();
        let indent = line.len() - code.len();
        let mut rest = code;
        for prefix in [
            "pub(crate) ",
            "pub(super) ",
            "pub ",
            "async ",
            "const ",
            "unsafe ",
        ] {
            rest = rest.strip_prefix(prefix).unwrap_or(rest);
        }
        let Some(signature) = rest.strip_prefix("fn ") else {
            continue;
        };
        let name: String = signature
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // Where the signature ends: at its body's `{` or at a `;`.
        let Some(open) = (i..lines.len()).find(|&j| {
            let l = lines[j].trim_end();
            l.ends_with('{') || l.ends_with(';') || l.ends_with('}')
        }) else {
            continue;
        };
        if lines[open].trim_end().ends_with(';') {
            continue;
        }
        let close = format!("{}}}", " ".repeat(indent));
        let end = (open..lines.len())
            .find(|&j| {
                lines[j].trim_end() == close || (j == open && lines[j].trim_end().ends_with('}'))
            })
            .unwrap_or(lines.len() - 1);
        let length = end - i + 1;
        if length > max {
            out.push((i + 1, name, length));
        }
    }
    out
}

#[test]
fn no_function_of_the_service_or_the_dashboard_is_over_150_lines() {
    let mut problems = Vec::new();
    for dir in ["server/src", "cli/src", "frontend/src"] {
        let mut files = Vec::new();
        rust_files(&root().join(dir), &mut files);
        for file in files {
            let text = std::fs::read_to_string(&file).expect("a source file");
            for (line, name, length) in long_functions(&text, MAX_FUNCTION_LINES) {
                let shown = file
                    .strip_prefix(root())
                    .unwrap_or(&file)
                    .display()
                    .to_string();
                problems.push(format!("{shown}:{line}: `{name}` is {length} lines"));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines (split them):\n{}",
        problems.join("\n")
    );
}

#[test]
fn a_long_function_is_found_and_a_declaration_is_not_one() {
    let body = "    x += 1;\n".repeat(5);
    let text = format!(
        "trait T {{\n    fn declared(&self) -> u8;\n}}\n\npub async fn long(\n    a: u8,\n) -> u8 {{\n{body}    a\n}}\n\nfn short() {{}}\n"
    );
    assert_eq!(long_functions(&text, 5), vec![(5, "long".to_owned(), 10)]);
    assert!(long_functions(&text, 10).is_empty());
}

/// The model's command line builds without the service: its crate takes no database, HTTP or
/// async runtime, nor the server crate (ARCHITECTURE.md, "Crates").
#[test]
fn the_command_line_builds_without_the_service() {
    let names = dependencies("cli/Cargo.toml");
    assert!(names.iter().any(|n| n == "pumpwatch-core"), "{names:?}");
    for forbidden in [
        "pumpwatch-server",
        "sqlx",
        "axum",
        "tokio",
        "tower-http",
        "reqwest",
    ] {
        assert!(
            !names.iter().any(|n| n == forbidden),
            "cli/Cargo.toml depends on `{forbidden}`: the command line must build without the service"
        );
    }
}

/// The names in a manifest's `[dependencies]` table.
fn dependencies(manifest: &str) -> Vec<String> {
    let text = std::fs::read_to_string(root().join(manifest)).expect("a manifest");
    text.split("[dependencies]")
        .nth(1)
        .unwrap_or_else(|| panic!("{manifest}: a [dependencies] table"))
        .split("\n[")
        .next()
        .unwrap_or_default()
        .lines()
        .filter_map(|l| l.split(['=', '.']).next())
        .map(str::trim)
        .filter(|n| !n.is_empty() && !n.starts_with('#'))
        .map(str::to_owned)
        .collect()
}

#[test]
fn the_log_reader_depends_on_nothing_of_pumpwatch() {
    let names = dependencies("log/Cargo.toml");
    assert!(names.iter().any(|n| n == "csv"), "{names:?}");
    if let Some(ours) = names.iter().find(|n| n.starts_with("pumpwatch")) {
        panic!(
            "log/Cargo.toml depends on `{ours}`: the log reader is read by the core, the service \
             and the dashboard, and uses none of them"
        );
    }
}
