//! The workspace's layering, read from `cargo metadata`: the rules of docs/architecture.md
//! ("who may depend on whom") fail this test as soon as a Cargo.toml breaks one.
//!
//! Only normal and build dependencies count (a test-only dependency does not ship), and they
//! count transitively: `dff` may not reach `optics` through any other workspace crate either.

#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// Workspace crate → the workspace crates it depends on directly (normal and build kinds).
type Graph = BTreeMap<String, BTreeSet<String>>;

/// One rule: `from` may not depend, directly or through others, on any crate in `forbidden`
/// (`None`: on no workspace crate at all).
struct Rule {
    from: &'static str,
    forbidden: Option<&'static [&'static str]>,
    why: &'static str,
}

const RULES: &[Rule] = &[
    Rule {
        from: "lcdepth-optics",
        forbidden: None,
        why: "the physics is plain math on plain data",
    },
    Rule {
        from: "lcdepth-simd",
        forbidden: None,
        why: "the kernels take buffers, not domain types",
    },
    Rule {
        from: "lcdepth-io",
        forbidden: None,
        why: "files and formats know no physics, so the solver can use them without it",
    },
    Rule {
        from: "lcdepth-dff",
        forbidden: Some(&[
            "lcdepth-render",
            "lcdepth-optics",
            "lcdepth-eval",
            "lcdepth-cli",
        ]),
        why: "the solver runs on captured stacks, without the simulator",
    },
    Rule {
        from: "lcdepth-render",
        forbidden: Some(&["lcdepth-dff", "lcdepth-eval", "lcdepth-cli"]),
        why: "the renderer knows nothing of solving or evaluating",
    },
    Rule {
        from: "lcdepth-eval",
        forbidden: Some(&["lcdepth-cli"]),
        why: "no library depends on the binary",
    },
];

/// Reads the workspace graph from `cargo metadata --no-deps`.
fn workspace_graph() -> Graph {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let packages = meta["packages"].as_array().unwrap();
    let members: BTreeSet<String> = packages
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_owned())
        .collect();
    packages
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["kind"].as_str() != Some("dev"))
                .map(|d| d["name"].as_str().unwrap().to_owned())
                .filter(|n| members.contains(n))
                .collect();
            (p["name"].as_str().unwrap().to_owned(), deps)
        })
        .collect()
}

/// Every workspace crate `from` reaches through its dependencies (not itself).
fn reachable(graph: &Graph, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo: Vec<&str> = vec![from];
    while let Some(c) = todo.pop() {
        for d in graph.get(c).into_iter().flatten() {
            if seen.insert(d.clone()) {
                todo.push(d);
            }
        }
    }
    seen
}

/// One line per broken rule.
fn violations(graph: &Graph, rules: &[Rule]) -> Vec<String> {
    let mut out = Vec::new();
    for r in rules {
        let reached = reachable(graph, r.from);
        let bad: Vec<&String> = reached
            .iter()
            .filter(|c| r.forbidden.is_none_or(|f| f.contains(&c.as_str())))
            .collect();
        if !bad.is_empty() {
            out.push(format!("{} depends on {bad:?}, but {}", r.from, r.why));
        }
    }
    // No library may depend on the binary crate.
    for (c, deps) in graph {
        if deps.contains("lcdepth-cli") {
            out.push(format!("{c} depends on lcdepth-cli, the binary"));
        }
    }
    out
}

#[test]
fn the_workspace_keeps_its_dependency_rules() {
    let graph = workspace_graph();
    for r in RULES {
        assert!(
            graph.contains_key(r.from),
            "{} is not a workspace crate",
            r.from
        );
    }
    let v = violations(&graph, RULES);
    assert!(v.is_empty(), "dependency rules broken:\n{}", v.join("\n"));
}

#[test]
fn a_broken_rule_is_reported_even_through_another_crate() {
    // dff → io → optics: dff reaches optics transitively.
    let mut g = Graph::new();
    let edge = |g: &mut Graph, a: &str, b: &[&str]| {
        g.insert(a.into(), b.iter().map(|s| s.to_string()).collect());
    };
    edge(&mut g, "lcdepth-dff", &["lcdepth-io"]);
    edge(&mut g, "lcdepth-io", &["lcdepth-optics"]);
    edge(&mut g, "lcdepth-optics", &[]);
    edge(&mut g, "lcdepth-eval", &["lcdepth-cli"]);
    let v = violations(&g, RULES);
    assert!(v.iter().any(|l| l.starts_with("lcdepth-dff depends on")));
    assert!(v.iter().any(|l| l.starts_with("lcdepth-io depends on")));
    assert!(v.iter().any(|l| l.starts_with("lcdepth-eval depends on")));
    assert!(v.iter().any(|l| l.contains("the binary")));
    assert!(violations(&Graph::new(), RULES).is_empty());
}
