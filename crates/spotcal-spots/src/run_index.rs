//! Which component owns which pixels, by row: the spatial index that lets each spot's
//! measurement window find the other components inside it.
//!
//! A spot's measurement must leave out the pixels of its neighbours. Asking every other
//! component whether it reaches into the window costs O(spots) per spot, O(spots^2) per
//! frame: 262,144 one-pixel spots in a megapixel frame did not finish in ten minutes.
//! Instead every run of every measured component goes into one table bucketed by row and
//! sorted by `x0` within the row (runs of distinct components never overlap, so `x1` is
//! sorted too). A window then reads, row by row, a binary search and the runs that
//! actually cross it: O(window height x log(runs per row) + pixels marked). Building the
//! table is a counting sort by row plus a sort within each row, O(height + runs log runs),
//! and it holds three words per run: memory stays proportional to the runs (D11), with no
//! label image.

use crate::components::Component;

/// One run `[x0, x1)` of component `comp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Entry {
    x0: usize,
    x1: usize,
    comp: usize,
}

/// The runs of a list of components, bucketed by row. Read-only once built: each
/// measuring thread queries it through its own [`RunCursor`].
#[derive(Debug, Clone, Default)]
pub(crate) struct RunIndex {
    /// Entries of row `y` are `entries[row_start[y]..row_start[y + 1]]`.
    row_start: Vec<usize>,
    entries: Vec<Entry>,
}

/// A reader of a [`RunIndex`] that remembers, per row, where its previous query's first
/// run was, and starts the next query's search there. Components are measured in raster
/// order, so the windows of consecutive spots overlap and the answer is a step or two
/// away, where a binary search over a row of a dense lattice (512 runs) costs ten probes.
/// Any hint gives the same answer, so cursors starting anywhere in the frame agree.
#[derive(Debug, Clone)]
pub(crate) struct RunCursor<'a> {
    index: &'a RunIndex,
    /// Per row, an index into `entries`; it starts at the row's end.
    hint: Vec<usize>,
}

impl RunIndex {
    /// Index the runs of `comps` (component `i` of the slice is `comp == i`) in a frame
    /// of `height` rows.
    pub(crate) fn new(comps: &[Component], height: usize) -> Self {
        let mut row_start = vec![0usize; height + 1];
        for c in comps {
            for r in &c.runs {
                if r.y < height {
                    row_start[r.y + 1] += 1;
                }
            }
        }
        for y in 0..height {
            row_start[y + 1] += row_start[y];
        }
        let mut fill = row_start.clone();
        let empty = Entry {
            x0: 0,
            x1: 0,
            comp: usize::MAX,
        };
        let mut entries = vec![empty; row_start[height]];
        for (comp, c) in comps.iter().enumerate() {
            for r in &c.runs {
                if r.y < height {
                    entries[fill[r.y]] = Entry {
                        x0: r.x0,
                        x1: r.x1,
                        comp,
                    };
                    fill[r.y] += 1;
                }
            }
        }
        for y in 0..height {
            let row = &mut entries[row_start[y]..row_start[y + 1]];
            // Components come in raster order of their first pixel, so most rows are
            // already sorted; the check saves the sort call there.
            if !row.is_sorted_by_key(|e| e.x0) {
                row.sort_unstable_by_key(|e| e.x0);
            }
        }
        Self { row_start, entries }
    }

    /// A fresh cursor over the index.
    pub(crate) fn cursor(&self) -> RunCursor<'_> {
        RunCursor {
            index: self,
            hint: self.row_start.get(1..).unwrap_or_default().to_vec(),
        }
    }
}

impl RunCursor<'_> {
    /// Call `mark(y, xa, xb)` for every run piece `[xa, xb)` in row `y` inside the
    /// inclusive box `[x0, x1] x [y0, y1]` that belongs to an indexed component other than
    /// `skip`.
    pub(crate) fn for_each_other(
        &mut self,
        skip: usize,
        [x0, y0, x1, y1]: [usize; 4],
        mut mark: impl FnMut(usize, usize, usize),
    ) {
        let RunIndex { row_start, entries } = self.index;
        // Rows of the box that the table holds (`hint` has one entry per row).
        let end = y1.saturating_add(1).min(self.hint.len());
        for y in y0..end {
            let (a, b) = (row_start[y], row_start[y + 1]);
            if a == b {
                continue;
            }
            let row = &entries[a..b];
            // First run that ends after x0 (runs are disjoint: x1 is sorted as x0 is).
            let first = first_ending_after(row, x0, self.hint[y].saturating_sub(a));
            self.hint[y] = a + first;
            for e in &row[first..] {
                if e.x0 > x1 {
                    break;
                }
                if e.comp != skip {
                    mark(y, e.x0.max(x0), e.x1.min(x1 + 1));
                }
            }
        }
    }
}

/// The number of leading runs of `row` that end at or before `x0` (`row` is sorted by
/// `x1`), found by galloping from `hint` in the direction of the answer: O(log distance)
/// probes instead of O(log runs). Any `hint` gives the same answer.
#[inline]
fn first_ending_after(row: &[Entry], x0: usize, hint: usize) -> usize {
    let before = |e: &Entry| e.x1 <= x0;
    let h = hint.min(row.len());
    // The usual answers, for windows of consecutive spots in raster order: the hint
    // itself or the run after it.
    let answer = |i: usize| {
        (i == 0 || row.get(i - 1).is_some_and(before)) && row.get(i).is_none_or(|e| !before(e))
    };
    if answer(h) {
        return h;
    }
    if h < row.len() && answer(h + 1) {
        return h + 1;
    }
    if row.get(h).is_some_and(before) {
        // The answer is in (h, len]: double the step while the probe is still before.
        let (mut lo, mut step) = (h + 1, 1);
        while lo + step <= row.len() && before(&row[lo + step - 1]) {
            lo += step;
            step *= 2;
        }
        let hi = (lo + step - 1).min(row.len());
        lo + row[lo..hi].partition_point(before)
    } else {
        // The answer is in [0, h]: the same towards the start.
        let (mut hi, mut step) = (h, 1);
        while hi >= step && !before(&row[hi - step]) {
            hi -= step;
            step *= 2;
        }
        let lo = if hi >= step { hi - step + 1 } else { 0 };
        lo + row[lo..hi].partition_point(before)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::{Run, label};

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

    /// The galloping search agrees with a binary search from every hint.
    #[test]
    fn first_ending_after_matches_partition_point() {
        let row: Vec<Entry> = (0..37)
            .map(|i| Entry {
                x0: 3 * i,
                x1: 3 * i + 2,
                comp: i,
            })
            .collect();
        for len in [0, 1, 2, 5, 37] {
            let row = &row[..len];
            for x0 in 0..120 {
                let want = row.partition_point(|e| e.x1 <= x0);
                for hint in 0..len + 3 {
                    assert_eq!(first_ending_after(row, x0, hint), want, "{len} {x0} {hint}");
                }
            }
        }
    }

    /// The index marks exactly what a scan over every other component would.
    #[test]
    fn marks_the_same_pixels_as_a_scan_of_every_component() {
        let comps = from_mask(&[
            "##..#..###",
            "#..##.#...",
            "..#...#.##",
            "###..#...#",
            "....##..#.",
        ]);
        let index = RunIndex::new(&comps, 5);
        let mut index = index.cursor();
        for skip in 0..comps.len() {
            for bbox in [[0, 0, 9, 4], [2, 1, 6, 3], [9, 0, 9, 4], [3, 2, 3, 2]] {
                let mut got = Vec::new();
                index.for_each_other(skip, bbox, |y, xa, xb| got.extend((xa..xb).map(|x| (x, y))));
                let mut want = Vec::new();
                for (j, c) in comps.iter().enumerate() {
                    for r in c.runs.iter().filter(|_| j != skip) {
                        for x in r.x0..r.x1 {
                            let inside = (bbox[0]..=bbox[2]).contains(&x)
                                && (bbox[1]..=bbox[3]).contains(&r.y);
                            if inside {
                                want.push((x, r.y));
                            }
                        }
                    }
                }
                got.sort_unstable();
                want.sort_unstable();
                assert_eq!(got, want, "skip {skip}, box {bbox:?}");
            }
        }
    }
}
