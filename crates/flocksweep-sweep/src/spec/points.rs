//! The grid points of a sweep, decoded on demand from the axes: a grid of 10⁶ points takes the
//! memory of its axes' values, not 10⁶ parameter sets.
//!
//! A sweep's points are the concatenation of one block per case (`[[cases]]`, or one block
//! without them); within a block, point `flat` is the mixed-radix decoding of `flat` over the
//! block's axes in canonical order, the last axis fastest.

use flocksweep_model::Params;
use flocksweep_model::params::{PARAMS, ParamValue};

/// One grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Its parameters.
    pub params: Params,
    /// The case it comes from (0 without `[[cases]]`).
    pub case: u32,
}

/// The points of one case: its fixed parameters and its axes.
#[derive(Debug, Clone)]
struct Block {
    /// Index of its first point among all points.
    start: usize,
    /// Number of points: the product of the axes' lengths.
    len: usize,
    case: u32,
    /// Every parameter that does not vary over the block.
    base: Params,
    /// (row of `PARAMS`, values) per axis, in canonical order.
    axes: Vec<(usize, Vec<ParamValue>)>,
}

/// Every grid point of a sweep, in expansion order.
#[derive(Debug, Clone, Default)]
pub struct Points {
    blocks: Vec<Block>,
    len: usize,
}

impl Points {
    /// No points.
    pub fn new() -> Points {
        Points::default()
    }

    /// Appends the block of case `case`: `base` with each combination of the axes' values
    /// (`(row of PARAMS, values)`, in canonical order), the last axis fastest.
    pub fn push_block(&mut self, case: u32, base: Params, axes: Vec<(usize, Vec<ParamValue>)>) {
        let len = axes.iter().map(|a| a.1.len()).product();
        self.blocks.push(Block {
            start: self.len,
            len,
            case,
            base,
            axes,
        });
        self.len += len;
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Point `i` of the expansion order. Panics when `i >= len()`.
    pub fn get(&self, i: usize) -> Point {
        assert!(i < self.len, "point {i} of {}", self.len);
        let b = self
            .blocks
            .partition_point(|b| b.start + b.len <= i)
            .min(self.blocks.len() - 1);
        let block = &self.blocks[b];
        let mut rest = i - block.start;
        let mut params = block.base.clone();
        for (row, values) in block.axes.iter().rev() {
            PARAMS[*row].set(&mut params, values[rest % values.len()]);
            rest /= values.len();
        }
        Point {
            params,
            case: block.case,
        }
    }

    /// The parameters of point `i`.
    pub fn params(&self, i: usize) -> Params {
        self.get(i).params
    }

    /// Every value parameter `name` takes over the points (with repeats; none for an unknown
    /// name): the axis values of the blocks where it varies, the fixed value elsewhere.
    pub fn values_of(&self, name: &str) -> Vec<ParamValue> {
        let Some(row) = PARAMS.iter().position(|d| d.name == name) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for b in self.blocks.iter().filter(|b| b.len > 0) {
            match b.axes.iter().find(|a| a.0 == row) {
                Some((_, values)) => out.extend_from_slice(values),
                None => out.push(PARAMS[row].get(&b.base)),
            }
        }
        out
    }

    /// The number of cases: one more than the largest case of a point (1 with no points).
    pub fn cases(&self) -> u32 {
        self.blocks
            .iter()
            .filter(|b| b.len > 0)
            .map(|b| b.case + 1)
            .max()
            .unwrap_or(1)
    }

    /// Points `range`, in order.
    pub fn range(
        &self,
        range: std::ops::Range<usize>,
    ) -> impl ExactSizeIterator<Item = Point> + Clone + '_ {
        assert!(range.end <= self.len, "points {range:?} of {}", self.len);
        range.map(|i| self.get(i))
    }

    /// Every point, in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = Point> + Clone + '_ {
        self.range(0..self.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flocksweep_model::params::param;

    fn row(name: &str) -> usize {
        PARAMS.iter().position(|d| d.name == name).unwrap()
    }

    /// The points written out plainly, block by block, with nested loops.
    #[test]
    fn decoding_matches_nested_loops() {
        let mut points = Points::new();
        let base = Params::paper_defaults();
        let rs = [0.5, 1.0, 1.5];
        let ks = [0.0, 2.0];
        let ns = [10, 20, 30, 40];
        points.push_block(
            0,
            base.clone(),
            vec![
                (row("k"), ks.iter().map(|&v| ParamValue::Real(v)).collect()),
                (row("r"), rs.iter().map(|&v| ParamValue::Real(v)).collect()),
            ],
        );
        points.push_block(
            1,
            base.clone(),
            vec![(row("n"), ns.iter().map(|&v| ParamValue::Count(v)).collect())],
        );
        points.push_block(2, base.clone(), vec![]);
        let mut expected = Vec::new();
        for &k in &ks {
            for &r in &rs {
                let mut p = base.clone();
                p.coupling = k;
                p.radius = r;
                expected.push(Point { params: p, case: 0 });
            }
        }
        for &n in &ns {
            let mut p = base.clone();
            param("n").unwrap().set(&mut p, ParamValue::Count(n));
            expected.push(Point { params: p, case: 1 });
        }
        expected.push(Point {
            params: base.clone(),
            case: 2,
        });
        assert_eq!(points.len(), expected.len());
        assert_eq!(points.iter().collect::<Vec<_>>(), expected);
        for (i, e) in expected.iter().enumerate() {
            assert_eq!(&points.get(i), e);
        }
        assert_eq!(points.range(6..9).collect::<Vec<_>>(), expected[6..9]);
        for def in &PARAMS {
            let mut taken: Vec<String> = points
                .values_of(def.name)
                .iter()
                .map(|v| v.to_string())
                .collect();
            let mut plain: Vec<String> = expected
                .iter()
                .map(|p| def.get(&p.params).to_string())
                .collect();
            for v in [&mut taken, &mut plain] {
                v.sort();
                v.dedup();
            }
            assert_eq!(taken, plain, "{}", def.name);
        }
    }

    #[test]
    #[should_panic(expected = "point 6 of 6")]
    fn past_the_end_panics() {
        let mut points = Points::new();
        points.push_block(
            0,
            Params::paper_defaults(),
            vec![(
                row("r"),
                (0..6).map(|i| ParamValue::Real(i as f64)).collect(),
            )],
        );
        points.get(6);
    }
}
