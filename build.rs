// The build's identity for dataset provenance (manifest.json, Parquet metadata, card):
// the git commit through the `git` command line (vergen-gitcl: no libgit2 or gix build),
// the rustc version and the target triple.
use vergen_gitcl::{Cargo, Emitter, Gitcl, Rustc};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let git = Gitcl::builder().sha(false).commit_timestamp(true).build();
    let rustc = Rustc::builder().semver(true).build();
    let cargo = Cargo::builder().target_triple(true).build();
    Emitter::default().add_instructions(&git)?.add_instructions(&rustc)?.add_instructions(&cargo)?.emit()?;
    Ok(())
}
