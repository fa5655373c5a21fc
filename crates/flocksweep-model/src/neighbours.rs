//! How the flocking step finds neighbours: a choice of the caller, like [`crate::Kernel`], that
//! changes only the order of summation, never which pairs count.

/// How the flocking step finds each agent's neighbours. Both give the same sums up to the
/// order of summation (agreement to about 1e-15 per step); each is deterministic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Neighbours {
    /// The cell list where it visits clearly fewer pairs than all-pairs, else all-pairs: decided
    /// each step from the state, so the same run makes the same choices everywhere.
    #[default]
    Auto,
    /// Every pair i < j.
    AllPairs,
    /// A uniform grid of cells of side r: the cell list.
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
