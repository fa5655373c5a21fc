//! How the flocking step finds neighbours: a choice of the caller, like [`crate::Kernel`], that
//! never changes which pairs count.

/// How the flocking step finds each agent's neighbours. `Auto` and `AllPairs` give the same
/// bits; `Cells` sums in another order (agreement to about 1e-15 per step). Each is
/// deterministic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "kebab-case")]
pub enum Neighbours {
    /// The all-pairs tiles, leaving out the tiles whose blocks' bounding boxes are at least r
    /// apart (see `blocks.rs`): the bits of [`Neighbours::AllPairs`], faster wherever agents
    /// are spread out or clustered apart.
    #[default]
    Auto,
    /// Every pair i < j, every step: the reference.
    AllPairs,
    /// A uniform grid of cells of side r: the cell list (its own order of summation).
    Cells,
}

impl Neighbours {
    /// Every neighbour search.
    pub const ALL: &'static [Neighbours] = <Neighbours as strum::VariantArray>::VARIANTS;

    /// Lower-case name (`auto`, `all-pairs`, `cells`).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// Parses [`Neighbours::name`].
    pub fn from_name(name: &str) -> Option<Neighbours> {
        Neighbours::ALL.iter().copied().find(|k| k.name() == name)
    }
}

impl std::str::FromStr for Neighbours {
    type Err = String;

    /// [`Neighbours::from_name`], with an error that names the value and the choices.
    fn from_str(s: &str) -> Result<Neighbours, String> {
        Neighbours::from_name(s).ok_or_else(|| {
            let names: Vec<_> = Neighbours::ALL.iter().map(|n| n.name()).collect();
            format!("unknown neighbour search {s:?} ({})", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_those_of_the_command_line_and_parse_back() {
        let names: Vec<_> = Neighbours::ALL.iter().map(|n| n.name()).collect();
        assert_eq!(names, ["auto", "all-pairs", "cells"]);
        for &n in Neighbours::ALL {
            assert_eq!(n.name().parse::<Neighbours>(), Ok(n));
        }
        assert_eq!(
            "grid".parse::<Neighbours>().unwrap_err(),
            "unknown neighbour search \"grid\" (auto, all-pairs, cells)"
        );
    }
}
