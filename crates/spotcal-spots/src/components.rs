//! 8-connected components over the whole frame in one pass, on runs.
//!
//! Each row is scanned once for runs of foreground pixels; a run is joined (union-find)
//! to every run of the previous row it touches, diagonals included. Memory is
//! proportional to the number of runs, not pixels: no label image is allocated (see
//! `docs/decisions.md` for the comparison with `imageproc::region_labelling`).

/// A horizontal run of foreground pixels `[x0, x1)` in row `y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Run {
    pub y: usize,
    pub x0: usize,
    pub x1: usize,
}

/// One connected component: its runs and bounding box (inclusive).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Component {
    pub runs: Vec<Run>,
    pub area: usize,
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Component {
    /// Whether (x, y) belongs to the component.
    pub fn contains(&self, x: usize, y: usize) -> bool {
        self.runs
            .iter()
            .any(|r| r.y == y && (r.x0..r.x1).contains(&x))
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi] = lo;
    }
}

/// Label the foreground of a `width` x `height` frame. `row_runs(y, out)` appends the
/// runs of row y (sorted, non-overlapping) to `out`. Components come out in raster
/// order of their first pixel.
pub(crate) fn label(
    height: usize,
    mut row_runs: impl FnMut(usize, &mut Vec<Run>),
) -> Vec<Component> {
    let mut runs: Vec<Run> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let mut prev = 0..0; // indices of the previous row's runs
    for y in 0..height {
        let start = runs.len();
        row_runs(y, &mut runs);
        for i in start..runs.len() {
            parent.push(i);
        }
        // Join with the previous row: 8-connected overlap is x0 <= p.x1 && p.x0 <= x1
        // (half-open runs, one pixel of slack on either side).
        let mut j = prev.start;
        for i in start..runs.len() {
            let r = runs[i];
            while j < prev.end && runs[j].x1 < r.x0 {
                j += 1;
            }
            let mut k = j;
            while k < prev.end && runs[k].x0 <= r.x1 {
                union(&mut parent, i, k);
                k += 1;
            }
        }
        prev = start..runs.len();
    }
    // Group runs by root, roots in order of first appearance (raster order).
    let mut slot = vec![usize::MAX; runs.len()];
    let mut comps: Vec<Component> = Vec::new();
    for i in 0..runs.len() {
        let root = find(&mut parent, i);
        if slot[root] == usize::MAX {
            slot[root] = comps.len();
            let r = runs[i];
            comps.push(Component {
                runs: Vec::new(),
                area: 0,
                x0: r.x0,
                y0: r.y,
                x1: r.x1 - 1,
                y1: r.y,
            });
        }
        let c = &mut comps[slot[root]];
        let r = runs[i];
        c.area += r.x1 - r.x0;
        c.x0 = c.x0.min(r.x0);
        c.x1 = c.x1.max(r.x1 - 1);
        c.y1 = c.y1.max(r.y);
        c.runs.push(r);
    }
    comps
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_mask(mask: &[&str]) -> Vec<Component> {
        label(mask.len(), |y, out| {
            let row = mask[y].as_bytes();
            let mut x = 0;
            while x < row.len() {
                if row[x] == b'#' {
                    let x0 = x;
                    while x < row.len() && row[x] == b'#' {
                        x += 1;
                    }
                    out.push(Run { y, x0, x1: x });
                } else {
                    x += 1;
                }
            }
        })
    }

    #[test]
    fn eight_connectivity_and_u_shapes() {
        let c = from_mask(&["#..#", ".#.#", "..##", "#..."]);
        // The diagonal chain and the right column join at the bottom; the lone pixel
        // at (0, 3) touches (1, 2)? No: (1, 2) is '.', so it is separate.
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].area, 6);
        assert_eq!((c[0].x0, c[0].y0, c[0].x1, c[0].y1), (0, 0, 3, 2));
        assert_eq!(c[1].area, 1);
        let u = from_mask(&["#.#", "#.#", "###"]);
        assert_eq!(u.len(), 1);
        assert_eq!(u[0].area, 7);
        assert!(u[0].contains(1, 2) && !u[0].contains(1, 0));
    }

    #[test]
    fn separate_blobs_stay_separate() {
        let c = from_mask(&["##..##", "##..##", "......", "..##.."]);
        assert_eq!(c.len(), 3);
        assert!(c.iter().all(|c| c.area == 4 || c.area == 2));
    }
}
