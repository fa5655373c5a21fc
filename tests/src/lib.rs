//! End-to-end tests live in `tests/`, as one test binary (`tests/main.rs`) whose modules are
//! the suites.
