//! Runs `n` control steps of the whole simulator or `n` steps of the bare rapier2d world with
//! the same bodies, for counting instructions under `valgrind --tool=callgrind` (a count that,
//! unlike wall time, does not depend on what else the machine is doing).
//!
//! `cargo run --release -p cpg-snake --example instruction_ratio -- env|env-published|bare|touched|written [n]`
//!
//! `env-published` is the simulator writing its servos and wheels through rapier's `get_mut`,
//! as a build without the `patched-rapier` feature does (the same trajectory). `written` needs
//! the velocity-only access of the patched rapier2d (the `patched-rapier` feature, which this
//! crate's examples have inside the workspace).

#[path = "../benches/support/bare.rs"]
mod bare;

use cpg_snake::{Snake, SnakeParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let which = args.first().map(String::as_str).unwrap_or("env");
    let n: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let walls = bare::crank_walls();
    let params = SnakeParams::default();
    match which {
        "env" | "env-published" => {
            let mut s = Snake::new(params, &walls, bare::start())?;
            if which == "env-published" {
                s.use_published_body_access();
            }
            let mut acc = 0.0;
            for _ in 0..n {
                let r = s.step(0)?;
                let o = s.observe();
                acc += o.d + o.nu + f64::from(u8::from(r.contact));
            }
            println!("{acc}");
        }
        "bare" => {
            let mut w = bare::bare(&params, &walls);
            for _ in 0..n {
                w.step();
            }
            println!("{}", w.bodies.len());
        }
        "touched" | "written" => {
            // The bare loop, but every link's velocity is written each step, as the servos and
            // wheels do: through `&mut RigidBody`, which makes rapier rebuild its joint
            // assembly (touched), or through the velocity-only access, which keeps it
            // (written).
            let mut w = bare::bare(&params, &walls);
            let links = w.links();
            for _ in 0..n {
                if which == "written" {
                    #[cfg(feature = "patched-rapier")]
                    w.write(&links);
                    #[cfg(not(feature = "patched-rapier"))]
                    return Err("`written` needs the patched-rapier feature".into());
                } else {
                    w.touch(&links);
                }
                w.step();
            }
            println!("{}", w.bodies.len());
        }
        other => return Err(format!("unknown mode {other}").into()),
    }
    Ok(())
}
