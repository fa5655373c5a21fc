//! How the flocking step finds neighbours: a choice of the caller, like [`crate::Kernel`], that
//! never changes which pairs count.

/// How the flocking step finds each agent's neighbours. `Auto` and `AllPairs` give the same
/// bits; `Cells` sums in another order (agreement to about 1e-15 per step). Each is
/// deterministic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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
    /// Lower-case name (`auto`, `all-pairs`, `cells`).
    pub fn name(self) -> &'static str {
        match self {
            Neighbours::Auto => "auto",
            Neighbours::AllPairs => "all-pairs",
            Neighbours::Cells => "cells",
        }
    }

    /// Parses [`Neighbours::name`].
    pub fn from_name(name: &str) -> Option<Neighbours> {
        match name {
            "auto" => Some(Neighbours::Auto),
            "all-pairs" => Some(Neighbours::AllPairs),
            "cells" => Some(Neighbours::Cells),
            _ => None,
        }
    }
}

impl std::str::FromStr for Neighbours {
    type Err = String;

    /// [`Neighbours::from_name`], with an error that names the value and the choices.
    fn from_str(s: &str) -> Result<Neighbours, String> {
        Neighbours::from_name(s)
            .ok_or_else(|| format!("unknown neighbour search {s:?} (auto, all-pairs, cells)"))
    }
}
