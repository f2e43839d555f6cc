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

/// A component's runs, in raster order. One run is held inline: a component on one row
/// (every spot of a lattice of tiny spots, 262,144 in a megapixel frame) then costs no
/// heap allocation, which cost more than labelling it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Runs {
    One(Run),
    Many(Vec<Run>),
}

impl Runs {
    /// Append a run (the second one moves both to the heap).
    pub fn push(&mut self, r: Run) {
        match self {
            Runs::One(first) => *self = Runs::Many(vec![*first, r]),
            Runs::Many(v) => v.push(r),
        }
    }
}

impl From<Vec<Run>> for Runs {
    fn from(v: Vec<Run>) -> Self {
        match v.as_slice() {
            [one] => Runs::One(*one),
            _ => Runs::Many(v),
        }
    }
}

impl std::ops::Deref for Runs {
    type Target = [Run];
    fn deref(&self) -> &[Run] {
        match self {
            Runs::One(r) => std::slice::from_ref(r),
            Runs::Many(v) => v,
        }
    }
}

impl<'a> IntoIterator for &'a Runs {
    type Item = &'a Run;
    type IntoIter = std::slice::Iter<'a, Run>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// One connected component: its runs and bounding box (inclusive).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Component {
    pub runs: Runs,
    pub area: usize,
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Component {
    /// Whether (x, y) belongs to the component (O(runs): tests only; the detector marks
    /// a component's pixels in its window instead).
    #[cfg(test)]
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
    for (i, &r) in runs.iter().enumerate() {
        let root = find(&mut parent, i);
        if slot[root] == usize::MAX {
            slot[root] = comps.len();
            comps.push(Component {
                runs: Runs::One(r),
                area: r.x1 - r.x0,
                x0: r.x0,
                y0: r.y,
                x1: r.x1 - 1,
                y1: r.y,
            });
            continue;
        }
        let c = &mut comps[slot[root]];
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

/// Split a component that holds several peaks (deblending, after SExtractor's
/// multi-threshold scheme, but exact in the level: a max-tree built by adding the
/// component's pixels in descending order with union-find).
///
/// Whenever two branches meet at level `t` and both are significant there (at least
/// `min_area` pixels, a peak at least `min_rise` above `t`, and a flux above `t` of at
/// least `MIN_CONTRAST` of the component's flux above `base`, SExtractor's
/// `DEBLEND_MINCONT`, so that noise bumps on a flat plateau do not count), each becomes a
/// part: its pixels above `t`. A branch that already holds parts keeps them. The result
/// is the parts if there are two or more, else `None` (the component stays whole).
/// `value(x, y)` reads the frame. Cost: O(n log n) in the component's area, nothing for
/// a component too small to hold two parts.
pub(crate) fn deblend(
    comp: &Component,
    value: &impl Fn(usize, usize) -> f64,
    base: f64,
    min_area: usize,
    min_rise: f64,
) -> Option<Vec<Component>> {
    const MIN_CONTRAST: f64 = 0.01;
    if comp.area < 2 * min_area.max(1) {
        return None;
    }
    let (bw, bh) = (comp.x1 - comp.x0 + 1, comp.y1 - comp.y0 + 1);
    let mut px: Vec<(f64, usize)> = Vec::with_capacity(comp.area);
    let (mut peak, mut total) = (f64::NEG_INFINITY, 0.0);
    for r in &comp.runs {
        for x in r.x0..r.x1 {
            let v = value(x, r.y);
            peak = peak.max(v);
            total += v - base;
            px.push((v, (r.y - comp.y0) * bw + (x - comp.x0)));
        }
    }
    if !(peak - base > 2.0 * min_rise) {
        return None;
    }
    px.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    let n = px.len();
    let mut order = vec![usize::MAX; bw * bh]; // local pixel -> its rank once added
    let mut parent: Vec<usize> = (0..n).collect();
    let mut area = vec![1usize; n];
    let mut top = vec![0.0f64; n];
    let mut sum = vec![0.0f64; n];
    // Members of each set as a linked list over ranks (no allocation per pixel); a
    // set's root is its list's head.
    let mut next = vec![usize::MAX; n];
    let mut tail: Vec<usize> = (0..n).collect();
    let mut parts: Vec<Vec<Vec<usize>>> = vec![Vec::new(); n];
    let members = |next: &[usize], head: usize| {
        let mut out = Vec::new();
        let mut i = head;
        while i != usize::MAX {
            out.push(px[i].1);
            i = next[i];
        }
        out
    };
    for k in 0..n {
        let (t, loc) = px[k];
        order[loc] = k;
        top[k] = t;
        sum[k] = t;
        let (lx, ly) = ((loc % bw) as isize, (loc / bw) as isize);
        for dy in -1isize..=1 {
            for dx in -1isize..=1 {
                let (nx, ny) = (lx + dx, ly + dy);
                if (dx == 0 && dy == 0)
                    || nx < 0
                    || ny < 0
                    || nx >= bw as isize
                    || ny >= bh as isize
                {
                    continue;
                }
                let q = order[ny as usize * bw + nx as usize];
                if q == usize::MAX {
                    continue;
                }
                let (a, b) = (find(&mut parent, k), find(&mut parent, q));
                if a == b {
                    continue;
                }
                let counts = |r: usize| {
                    !parts[r].is_empty()
                        || (area[r] >= min_area
                            && top[r] - t >= min_rise
                            && sum[r] - area[r] as f64 * t >= MIN_CONTRAST * total)
                };
                if counts(a) && counts(b) {
                    for r in [a, b] {
                        if parts[r].is_empty() {
                            let m = members(&next, r);
                            parts[r].push(m);
                        }
                    }
                }
                // Merge the smaller set into the larger.
                let (big, small) = if area[a] >= area[b] { (a, b) } else { (b, a) };
                parent[small] = big;
                area[big] += area[small];
                sum[big] += sum[small];
                top[big] = top[big].max(top[small]);
                next[tail[big]] = small;
                tail[big] = tail[small];
                let p = std::mem::take(&mut parts[small]);
                parts[big].extend(p);
            }
        }
    }
    let root = find(&mut parent, 0);
    if parts[root].len() < 2 {
        return None;
    }
    let parts = parts[root]
        .iter_mut()
        .map(|locs| {
            locs.sort_unstable();
            let mut runs: Vec<Run> = Vec::new();
            for &loc in locs.iter() {
                let (x, y) = (comp.x0 + loc % bw, comp.y0 + loc / bw);
                match runs.last_mut() {
                    Some(r) if r.y == y && r.x1 == x => r.x1 = x + 1,
                    _ => runs.push(Run {
                        y,
                        x0: x,
                        x1: x + 1,
                    }),
                }
            }
            let mut c = Component {
                area: locs.len(),
                x0: usize::MAX,
                y0: usize::MAX,
                x1: 0,
                y1: 0,
                runs: Runs::Many(Vec::new()),
            };
            for r in &runs {
                c.x0 = c.x0.min(r.x0);
                c.x1 = c.x1.max(r.x1 - 1);
                c.y0 = c.y0.min(r.y);
                c.y1 = c.y1.max(r.y);
            }
            c.runs = Runs::from(runs);
            c
        })
        .collect();
    Some(parts)
}

#[cfg(test)]
mod deblend_tests {
    use super::*;

    /// Components of `f > t` on a `w` x `h` grid.
    fn threshold(f: &impl Fn(usize, usize) -> f64, t: f64, w: usize, h: usize) -> Vec<Component> {
        label(h, |y, out| {
            let mut start = None;
            for x in 0..w {
                match (f(x, y) > t, start) {
                    (true, None) => start = Some(x),
                    (false, Some(s)) => {
                        out.push(Run { y, x0: s, x1: x });
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s) = start {
                out.push(Run { y, x0: s, x1: w });
            }
        })
    }

    #[test]
    fn two_touching_peaks_are_split_and_a_single_peak_is_not() {
        // Two Gaussian bumps 10 px apart on a 40 x 20 grid, joined at a low level.
        let (w, h) = (40usize, 20usize);
        let g = |x: usize, y: usize, cx: f64| {
            100.0 * (-((x as f64 - cx).powi(2) + (y as f64 - 10.0).powi(2)) / 8.0).exp()
        };
        let two = |x: usize, y: usize| g(x, y, 15.0) + g(x, y, 25.0);
        let comps = threshold(&two, 5.0, w, h);
        assert_eq!(comps.len(), 1);
        assert_eq!(
            deblend(&comps[0], &two, 5.0, 3, 3.0).map(|p| p.len()),
            Some(2)
        );
        // One bump (with a flat shoulder where the second was): no split.
        let one = |x: usize, y: usize| two(x, y).min(g(x, y, 15.0) + 1.0);
        let comps = threshold(&one, 5.0, w, h);
        assert_eq!(deblend(&comps[0], &one, 5.0, 3, 3.0), None);
    }
}
