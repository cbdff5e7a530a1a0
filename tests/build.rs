//! The README's first commands: `cargo build --release` and then
//! `cargo run --release -- run` must not compile the crate again (the build
//! script reads git without touching `.git/index`, and reruns only when
//! HEAD or a source file changes).

use std::process::Command;

#[test]
fn a_second_release_build_compiles_nothing() {
    let build = || {
        let o = Command::new(env!("CARGO"))
            .args(["build", "--release", "--offline", "--bin", "cellagg"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{err}");
        err
    };
    build();
    let err = build();
    assert!(
        !err.contains("Compiling"),
        "the second build compiled again:\n{err}"
    );
}
