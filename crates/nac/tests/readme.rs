//! The README's Rust example of "Your own task" is `examples/own_task.rs`, which cargo
//! compiles with the crate's examples: this test keeps the two the same, so the README never
//! shows code that does not build.

#[test]
fn the_readme_shows_the_own_task_example() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let Ok(readme) = std::fs::read_to_string(format!("{root}/README.md")) else {
        // Outside the repository (a packaged crate) there is no README to compare.
        return;
    };
    let example = include_str!("../examples/own_task.rs");
    let body = &example[example.find("use nac::").expect("the example's first use")..];
    let block = format!("```rust\n{body}```");
    assert!(
        readme.contains(&block),
        "README.md's \"Your own task\" Rust block differs from crates/nac/examples/own_task.rs"
    );
}
