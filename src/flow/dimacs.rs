//! The DIMACS-like min-cost-flow text of the muSSP sample, read and written.
//!
//! ```text
//! p min NODES ARCS          the problem line, before any n or a line
//! c any text                comments, anywhere
//! n ID SUPPLY               optional: marks the source (ID 1) or the sink (ID NODES); SUPPLY must be 0, the
//!                           flow amount being free (the muSSP sample writes these two lines)
//! a TAIL HEAD COST          an arc of capacity 1 (ids 1-based, COST a finite decimal number)
//! a TAIL HEAD LOW CAP COST  the same in standard DIMACS form, accepted with LOW 0 and CAP 1
//! ```
//!
//! Node 1 is the source and node NODES the sink. A detection or tracklet is a pair of nodes (pre, post) joined
//! by its own arc; nothing in the format marks the pairs, they are arcs like any other. Blank lines are
//! skipped; fields are separated by spaces or tabs.

use super::{Arc, Graph};
use crate::parse::ParseError;
use std::fmt::Write;

/// Reads the text of a file (`file` is its name, for errors) into a graph with node ids shifted to 0-based:
/// the source is node 0 and the sink node NODES − 1.
pub fn parse(file: &str, text: &str) -> Result<Graph, ParseError> {
    let mut problem: Option<(u64, usize, usize)> = None; // (line, nodes, arcs)
    let mut arcs: Vec<Arc> = Vec::new();
    let mut arc_lines: Vec<u64> = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = index as u64 + 1;
        let fields: Vec<&str> = raw.split([' ', '\t']).filter(|f| !f.is_empty()).collect();
        let Some(&kind) = fields.first() else { continue };
        let error = |field: &str, value: &str, expected: &str| ParseError::at_line(file, line, field, value, expected);
        match kind {
            "c" => {}
            "p" => {
                if let Some((first, _, _)) = problem {
                    return Err(error(
                        "p",
                        raw.trim(),
                        &format!("one problem line (the first is line {first})"),
                    ));
                }
                if fields.len() != 4 {
                    return Err(error("p", raw.trim(), "4 fields: p min NODES ARCS"));
                }
                if fields[1] != "min" {
                    return Err(error("problem", fields[1], "min (a min-cost-flow problem)"));
                }
                let nodes = integer(fields[2])
                    .filter(|n| (2..1 << 31).contains(n))
                    .ok_or_else(|| error("NODES", fields[2], "an integer from 2 to 2^31 − 1"))?;
                let arc_count = integer(fields[3])
                    .filter(|&m| m < 1 << 31)
                    .ok_or_else(|| error("ARCS", fields[3], "an integer from 0 to 2^31 − 1"))?;
                arcs.reserve(arc_count as usize);
                problem = Some((line, nodes as usize, arc_count as usize));
            }
            "n" | "a" => {
                let Some((_, nodes, arc_count)) = problem else {
                    return Err(error("", kind, "the problem line `p min NODES ARCS` first"));
                };
                let node = |field: &str, value: &str| {
                    integer(value)
                        .filter(|&v| v >= 1 && v as usize <= nodes)
                        .map(|v| (v - 1) as u32)
                        .ok_or_else(|| error(field, value, &format!("a node id from 1 to {nodes}")))
                };
                if kind == "n" {
                    if fields.len() != 3 {
                        return Err(error("n", raw.trim(), "3 fields: n ID SUPPLY"));
                    }
                    let id = node("ID", fields[1])?;
                    if id != 0 && id as usize != nodes - 1 {
                        return Err(error(
                            "ID",
                            fields[1],
                            &format!("1 (the source) or {nodes} (the sink): other nodes have no supply"),
                        ));
                    }
                    if integer(fields[2]) != Some(0) && fields[2].parse::<f64>() != Ok(0.0) {
                        return Err(error("SUPPLY", fields[2], "0 (the flow amount is free)"));
                    }
                    continue;
                }
                if arcs.len() == arc_count {
                    return Err(error(
                        "a",
                        raw.trim(),
                        &format!("no more than the {arc_count} arcs of the problem line"),
                    ));
                }
                let cost_field = match fields.len() {
                    4 => fields[3],
                    6 => {
                        if integer(fields[3]) != Some(0) {
                            return Err(error("LOW", fields[3], "0 (every arc has lower bound 0)"));
                        }
                        if integer(fields[4]) != Some(1) {
                            return Err(error("CAP", fields[4], "1 (every arc has capacity 1)"));
                        }
                        fields[5]
                    }
                    _ => {
                        return Err(error(
                            "a",
                            raw.trim(),
                            "4 fields `a TAIL HEAD COST` (or 6: `a TAIL HEAD 0 1 COST`)",
                        ))
                    }
                };
                let tail = node("TAIL", fields[1])?;
                let head = node("HEAD", fields[2])?;
                let cost = match cost_field.parse::<f64>() {
                    Ok(c) if c.is_finite() => c,
                    _ => return Err(error("COST", cost_field, "a finite number")),
                };
                if head == 0 {
                    return Err(error("HEAD", fields[2], "not 1: no arc enters the source"));
                }
                if tail as usize == nodes - 1 {
                    return Err(error(
                        "TAIL",
                        fields[1],
                        &format!("not {nodes}: no arc leaves the sink"),
                    ));
                }
                arcs.push(Arc { tail, head, cost });
                arc_lines.push(line);
            }
            _ => return Err(error("", kind, "a line starting with p, c, n or a")),
        }
    }
    let Some((p_line, nodes, arc_count)) = problem else {
        return Err(ParseError::in_file(file, "p", "", "a problem line `p min NODES ARCS`"));
    };
    if arcs.len() != arc_count {
        return Err(ParseError::at_line(
            file,
            p_line,
            "ARCS",
            &arc_count.to_string(),
            format!("the number of arc lines, {}", arcs.len()),
        ));
    }
    Graph::new(nodes, 0, (nodes - 1) as u32, arcs).map_err(|e| match e.arc() {
        Some(i) => ParseError::at_line(file, arc_lines[i], "a", &line_of(text, arc_lines[i]), e.to_string()),
        None => ParseError::in_file(file, "", "", e.to_string()),
    })
}

fn integer(text: &str) -> Option<u64> {
    text.parse::<u64>().ok()
}

fn line_of(text: &str, line: u64) -> String {
    text.lines().nth(line as usize - 1).unwrap_or("").trim().to_string()
}

/// Writes the graph in the format [`parse`] reads: the source becomes node 1, the sink node NODES, the other
/// nodes keep their order; arcs keep theirs. Costs are written in Rust's shortest form that reads back to the
/// same number, so `parse(to_dimacs(g))` is `g` whenever `g`'s source is node 0 and its sink the last node.
pub fn to_dimacs(graph: &Graph) -> String {
    let n = graph.node_count();
    let (s, t) = (graph.source(), graph.sink());
    // DIMACS id of each node: the source first, the sink last, the others in index order between.
    let mut id = vec![0u64; n];
    let mut next = 2u64;
    for v in 0..n as u32 {
        id[v as usize] = if v == s {
            1
        } else if v == t {
            n as u64
        } else {
            next += 1;
            next - 1
        };
    }
    let mut out = String::with_capacity(32 * graph.arcs().len() + 200);
    let m = graph.arcs().len();
    writeln!(out, "p min {n} {m}").expect("writing to a String");
    writeln!(
        out,
        "c unit-capacity min-cost flow, free flow amount: node 1 is the source, node {n} the sink"
    )
    .expect("writing to a String");
    writeln!(out, "n 1 0").expect("writing to a String");
    writeln!(out, "n {n} 0").expect("writing to a String");
    writeln!(out, "c arc has <tail> <head> <cost>").expect("writing to a String");
    for a in graph.arcs() {
        writeln!(out, "a {} {} {}", id[a.tail as usize], id[a.head as usize], a.cost).expect("writing to a String");
    }
    out
}
