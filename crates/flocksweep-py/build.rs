//! Records the git commit of the build for the provenance of results, with the command line's
//! build script, so that both front ends name the commit the same way.

#[path = "../flocksweep/build.rs"]
mod cli_build;

fn main() {
    cli_build::main();
}
