//! Marching squares: the zero set of a function sampled on a regular grid,
//! as polylines (linear interpolation along cell edges, saddles resolved by
//! the cell-centre average), joined across cells so each curve is one line.

use std::collections::HashMap;

/// A crossing point on a grid edge: horizontal edge (i, j)–(i+1, j) or
/// vertical edge (i, j)–(i, j+1). Each point lies on exactly one edge, so
/// two segments that share an edge key share the point.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
enum Edge {
    H(usize, usize),
    V(usize, usize),
}

/// Zero-level polylines of `values` (row-major, `nx` × `ny` nodes, node
/// (i, j) at index `j * nx + i`), in grid coordinates (i, j) as floats.
/// Cells with a non-finite corner are skipped.
pub fn zero_contours(values: &[f64], nx: usize, ny: usize) -> Vec<Vec<(f64, f64)>> {
    assert_eq!(values.len(), nx * ny);
    let v = |i: usize, j: usize| values[j * nx + i];
    let mut points: HashMap<Edge, (f64, f64)> = HashMap::new();
    let mut segments: Vec<(Edge, Edge)> = Vec::new();
    // Crossing along an edge between nodes with values a (at p) and b (at q).
    let lerp = |a: f64, b: f64| if a == b { 0.5 } else { a / (a - b) };
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let c = [v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)];
            if c.iter().any(|x| !x.is_finite()) {
                continue;
            }
            // Corners ≥ 0 count as inside; bit k for corner k.
            let case = c
                .iter()
                .enumerate()
                .filter(|(_, &x)| x >= 0.0)
                .fold(0u8, |m, (k, _)| m | 1 << k);
            if case == 0 || case == 15 {
                continue;
            }
            // Edges of the cell: bottom (0-1), right (1-2), top (3-2), left (0-3).
            let bottom = Edge::H(i, j);
            let right = Edge::V(i + 1, j);
            let top = Edge::H(i, j + 1);
            let left = Edge::V(i, j);
            let mut put = |e: Edge| {
                points.entry(e).or_insert_with(|| match e {
                    Edge::H(a, b) => {
                        let (p, q) = (v(a, b), v(a + 1, b));
                        (a as f64 + lerp(p, q), b as f64)
                    }
                    Edge::V(a, b) => {
                        let (p, q) = (v(a, b), v(a, b + 1));
                        (a as f64, b as f64 + lerp(p, q))
                    }
                });
                e
            };
            let centre = c.iter().sum::<f64>() / 4.0 >= 0.0;
            let pairs: &[(Edge, Edge)] = &match case {
                1 | 14 => vec![(left, bottom)],
                2 | 13 => vec![(bottom, right)],
                3 | 12 => vec![(left, right)],
                4 | 11 => vec![(right, top)],
                6 | 9 => vec![(bottom, top)],
                7 | 8 => vec![(left, top)],
                // Saddles: corners 0 and 2 inside (5) or 1 and 3 inside (10).
                5 if centre => vec![(left, top), (bottom, right)],
                5 => vec![(left, bottom), (right, top)],
                10 if centre => vec![(left, bottom), (right, top)],
                10 => vec![(left, top), (bottom, right)],
                _ => unreachable!("cases 0 and 15 are skipped"),
            };
            for &(a, b) in pairs {
                segments.push((put(a), put(b)));
            }
        }
    }
    join(&segments, &points)
}

/// Chains segments that share end points into polylines.
fn join(segments: &[(Edge, Edge)], points: &HashMap<Edge, (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut at: HashMap<Edge, Vec<usize>> = HashMap::new();
    for (k, &(a, b)) in segments.iter().enumerate() {
        at.entry(a).or_default().push(k);
        at.entry(b).or_default().push(k);
    }
    let mut used = vec![false; segments.len()];
    let mut lines = Vec::new();
    // Start at open ends first so open curves come out whole, then loops.
    let mut starts: Vec<usize> = (0..segments.len()).collect();
    starts.sort_by_key(|&k| {
        let (a, b) = segments[k];
        !(at[&a].len() == 1 || at[&b].len() == 1)
    });
    for s in starts {
        if used[s] {
            continue;
        }
        used[s] = true;
        let (a, b) = segments[s];
        let (mut chain, mut end) = if at[&b].len() == 1 && at[&a].len() != 1 {
            (vec![b, a], a)
        } else {
            (vec![a, b], b)
        };
        loop {
            let next = at[&end].iter().copied().find(|&k| !used[k]);
            let Some(k) = next else { break };
            used[k] = true;
            let (p, q) = segments[k];
            end = if p == end { q } else { p };
            chain.push(end);
        }
        lines.push(chain.iter().map(|e| points[e]).collect());
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_circle_is_one_closed_line() {
        let n = 41;
        let values: Vec<f64> = (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f64 - 20.0, (k / n) as f64 - 20.0);
                100.0 - i * i - j * j
            })
            .collect();
        let lines = zero_contours(&values, n, n);
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert_eq!(line.first(), line.last());
        for &(x, y) in line {
            let r = ((x - 20.0).powi(2) + (y - 20.0).powi(2)).sqrt();
            assert!((r - 10.0).abs() < 0.2, "r = {r}");
        }
    }

    #[test]
    fn a_line_is_one_open_polyline() {
        let n = 11;
        let values: Vec<f64> = (0..n * n).map(|k| (k % n) as f64 - 4.5).collect();
        let lines = zero_contours(&values, n, n);
        assert_eq!(lines.len(), 1);
        assert_eq!(lines[0].len(), n);
        assert!(lines[0].iter().all(|&(x, _)| (x - 4.5).abs() < 1e-12));
    }
}
