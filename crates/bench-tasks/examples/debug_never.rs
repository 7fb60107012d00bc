use bench_tasks::{CrankConfig, CrankTask};
fn main() {
    let mut t = CrankTask::new(CrankConfig::default(), 0).unwrap();
    let b = t.begin_episode().unwrap();
    println!("{:?} head {:?}", b, t.snake().head());
    for i in 1..=5000 {
        let o = t.step(0).unwrap();
        if i % 250 == 0 || o.end.is_some() {
            let s = t.snake().sensor();
            println!("{i} head ({:.2},{:.2}) d {:.2} nu {:.2} wall {} contact {} prog {:.2} end {:?}", t.snake().head().x, t.snake().head().y, s.d, s.nu, s.nearest_wall, o.contact, o.progress, o.end);
        }
        if o.end.is_some() { break; }
    }
}
