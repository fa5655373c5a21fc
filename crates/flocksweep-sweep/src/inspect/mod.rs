//! Reading a sweep folder without changing it: how far it is (`status`), what it holds so far
//! (`live`), what a spec will compute (`overview`) and what `plan` says of it (`plan`), and one job replayed (`replay`) into a run
//! folder (`run_folder`) and compared with the folder's row (`compare`).

pub mod compare;
pub mod live;
pub mod overview;
pub mod plan;
pub mod replay;
pub mod run_folder;
pub mod status;
