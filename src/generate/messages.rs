//! What `generate` says in words: the warnings about the path's chain and crossings and the
//! question about a given start, kept apart from the stage's data so that the prose can
//! change without touching the pipeline.

use super::{Crossing, Generated, StartQuestion};

impl Generated {
    /// One sentence per break of the path's chain, naming the segment, the tile and what
    /// was drawn there, for warnings.
    pub fn chain_lines(&self, path: &[[f64; 2]]) -> Vec<String> {
        let Some(chain) = &self.chain else {
            return Vec::new();
        };
        chain
            .breaks
            .iter()
            .map(|b| {
                let (c, r) = self.grid.col_row(b.tile);
                let (p, q) = (path[b.segment], path[(b.segment + 1).min(path.len() - 1)]);
                format!(
                    "the path's poses could not be chosen in one family: on segment {} ({}, {}) -> ({}, {}), none of the {} candidates of tile ({c}, {r}), nor the {} repair samples drawn there around the poses before it ({} feasible), continues those poses",
                    b.segment + 1,
                    p[0],
                    p[1],
                    q[0],
                    q[1],
                    b.candidates,
                    b.drawn,
                    b.found
                )
            })
            .collect()
    }

    /// One sentence per crossing, naming the path segment and the tiles, for warnings.
    pub fn crossing_lines(&self, path: &[[f64; 2]]) -> Vec<String> {
        let tile = |t: usize| {
            let (c, r) = self.grid.col_row(t);
            format!("({c}, {r})")
        };
        let segment = |i: usize| {
            let (a, b) = (path[i], path[(i + 1).min(path.len() - 1)]);
            format!(
                "segment {} ({}, {}) -> ({}, {})",
                i + 1,
                a[0],
                a[1],
                b[0],
                b[1]
            )
        };
        self.crossings
            .iter()
            .map(|c| match *c {
                Crossing::Seam { segment: i, a, b } => format!(
                    "the path crosses a seam on {}: tiles {} and {} hold incompatible poses, so the network is unreliable there",
                    segment(i),
                    tile(a),
                    tile(b)
                ),
                Crossing::Unfilled { segment: i, tile: t } => format!(
                    "the path passes through tile {} on {}, which holds fewer than keep rows ({})",
                    tile(t),
                    segment(i),
                    self.tiles[t].state.as_str()
                ),
                Crossing::Obstructed { segment: i, a, b } => format!(
                    "on {}, the best rows of tiles {} and {} are compatible, but the straight motion between them cuts an obstacle or crosses links (the tiles drew {} and {} repair samples), so a network that blends them cuts it there too: use `preselect solve --path` for exact, feasible poses",
                    segment(i),
                    tile(a),
                    tile(b),
                    self.tiles[a].repair_samples,
                    self.tiles[b].repair_samples
                ),
            })
            .collect()
    }
}

impl StartQuestion {
    /// One sentence for stderr and report.md.
    pub fn line(&self) -> String {
        let d = &self.data;
        let path = match d.chain {
            Some(c) => format!(
                "the path's poses were chosen jointly along {} tiles ({} break(s); {}), and the path crosses {} seam(s)",
                c.tiles,
                c.breaks,
                if c.laid {
                    "laid before the area grew"
                } else {
                    "the start grown from the chain's pose there"
                },
                d.path_seams
            ),
            None => format!("the path crosses {} seam(s)", d.path_seams),
        };
        format!(
            "the scenario's start ({}, {}) (tile ({}, {})): {path}; off the path, the area grown from it has {} component(s) and {} seam(s), and its first component (grown without repair, as `auto` scores starts) holds {} tiles, where `start = \"auto\"` would start from tile ({}, {}) (centre ({}, {})), whose first component holds {}",
            self.given[0],
            self.given[1],
            self.given_tile.0,
            self.given_tile.1,
            d.components,
            d.off_path_seams,
            self.first_component,
            self.auto_tile.0,
            self.auto_tile.1,
            self.auto_point[0],
            self.auto_point[1],
            self.auto_first_component,
        )
    }
}
