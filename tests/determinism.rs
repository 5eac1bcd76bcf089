//! Determinism (issue 7): the same inputs give byte-identical outputs across runs and
//! across `RAYON_NUM_THREADS=1/2/8`, for `transfer` and for `batch` (whose frame pool
//! follows `--jobs`; the thread count of both is varied here).

mod common;

use common::cli::{cosmetic_env, Scratch};

fn transfer_bytes(s: &Scratch, threads: &str, name: &str) -> Vec<u8> {
    let out = s.p(name);
    let args = [
        "transfer",
        "--before",
        &s.p("a.exr"),
        "--after",
        &s.p("astar.exr"),
        "--target",
        &s.p("b.png"),
        "--before-landmarks",
        &s.p("a.pts"),
        "--target-landmarks",
        &s.p("b.pts"),
        "-o",
        &out,
        "--lips-cover",
        "0.4",
        "--specular",
        "auto",
        "--match-exposure",
        "auto",
    ];
    let run = cosmetic_env(&args, &[("RAYON_NUM_THREADS", threads)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    std::fs::read(&out).unwrap()
}

#[test]
fn transfer_is_byte_identical_across_runs_and_thread_counts() {
    let s = Scratch::new();
    let first = transfer_bytes(&s, "1", "t1.exr");
    for (threads, name) in [("2", "t2.exr"), ("8", "t8.exr"), ("2", "t2b.exr"), ("1", "t1b.exr")] {
        assert!(transfer_bytes(&s, threads, name) == first, "RAYON_NUM_THREADS={threads} gave other bytes");
    }
}

#[test]
fn batch_is_byte_identical_across_runs_and_thread_counts() {
    let s = Scratch::new();
    let a = common::face("eileen_collins_nasa");
    std::fs::create_dir(s.path("plates")).unwrap();
    for k in 0..3 {
        let img = a.image.scaled(1.0 + 0.02 * k as f32);
        cosmetic::io::write_image(&s.path(&format!("plates/b.{}.exr", 1001 + k)), &img, &Default::default())
            .unwrap();
    }
    let mut outputs: Vec<Vec<Vec<u8>>> = Vec::new();
    for threads in ["1", "2", "8", "2"] {
        let out = format!("out{}", outputs.len());
        std::fs::create_dir(s.path(&out)).unwrap();
        let o = s.p(&format!("{out}/b.####.exr"));
        let args = [
            "batch",
            "--before",
            &s.p("a.exr"),
            "--after",
            &s.p("astar.exr"),
            "--before-landmarks",
            &s.p("a.pts"),
            "--target",
            &s.p("plates/b.####.exr"),
            "--target-landmarks",
            &s.p("b.pts"),
            "--frames",
            "1001-1003",
            "--jobs",
            threads,
            "-o",
            &o,
        ];
        let run = cosmetic_env(&args, &[("RAYON_NUM_THREADS", threads)]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        outputs.push(
            (1001..=1003).map(|f| std::fs::read(s.path(&format!("{out}/b.{f}.exr"))).unwrap()).collect(),
        );
    }
    for (i, o) in outputs.iter().enumerate().skip(1) {
        assert!(*o == outputs[0], "run {i} differs from run 0");
    }
}
