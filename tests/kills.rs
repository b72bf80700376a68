//! Kills at seeded points (issue 43): `dataset` with every export format SIGKILLed at 20
//! points of a 200-frame run and resumed after each, and `dataset merge` killed part-way and
//! resumed, leave exactly the folders of runs never killed.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{files, frames_done, run_ok, swarmcam, temp_dir};

/// Every export format: COCO, YOLO, BOP (depth, masks, models), the EXR and the MCAP file.
fn dataset(out: &Path, count: u32, extra: &[&str]) -> Command {
    let mut c = swarmcam();
    c.args(["dataset", "--out"])
        .arg(out)
        .args(["--count", &count.to_string(), "--seed", "43", "--quiet"])
        .args(["--formats", "coco,yolo,bop", "--exr", "--mcap"])
        .args(extra);
    c
}

/// Waits until `until` holds or `child` ends; then kills it with SIGKILL. Whether it had ended.
fn kill_when(child: &mut Child, until: impl Fn() -> bool) -> bool {
    let t0 = Instant::now();
    while !until() && t0.elapsed() < Duration::from_secs(600) {
        if child.try_wait().unwrap().is_some() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    false
}

fn spawn(cmd: &mut Command) -> Child {
    cmd.stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn issue_43_twenty_kills_resume_to_the_bytes_of_a_run_never_killed() {
    const N: u32 = 200;
    let d = temp_dir("kills", "dataset");
    let (clean, killed) = (d.join("clean"), d.join("killed"));
    run_ok(&mut dataset(&clean, N, &["--jobs", "2"]));
    // Twenty kill points, seeded: a count of finished frames each (0: while it starts).
    let mut rng = ChaCha8Rng::seed_from_u64(43);
    let mut points: Vec<usize> = (0..20).map(|_| rng.random_range(0..N as usize)).collect();
    points.sort();
    let mut kills = 0;
    for (k, &point) in points.iter().enumerate() {
        let resume: &[&str] = if k == 0 { &[] } else { &["--resume"] };
        let mut child = spawn(&mut dataset(
            &killed,
            N,
            &[resume, &["--jobs", "2"]].concat(),
        ));
        if kill_when(&mut child, || frames_done(&killed) >= point) {
            break;
        }
        kills += 1;
    }
    assert!(kills >= 15, "only {kills} of the 20 kills caught the run");
    assert!(!killed.join("manifest.json").exists() || frames_done(&killed) == N as usize);
    run_ok(&mut dataset(&killed, N, &["--resume", "--jobs", "2"]));
    let (a, b) = (files(&clean), files(&killed));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "other files after {kills} kills"
    );
    for (rel, data) in &a {
        assert!(b[rel] == *data, "{rel} differs after {kills} kills");
    }
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn issue_43_a_merge_killed_part_way_resumes_to_the_same_folder() {
    const N: u32 = 40;
    let d = temp_dir("kills", "merge");
    let shards = [d.join("s0"), d.join("s1")];
    for (i, s) in shards.iter().enumerate() {
        run_ok(&mut dataset(s, N, &["--shard", &format!("{i}/2")]));
    }
    let merge = |out: &Path, resume: bool| {
        let mut c = swarmcam();
        c.args(["dataset", "merge"])
            .args(&shards)
            .arg("--out")
            .arg(out)
            .arg("--quiet");
        if resume {
            c.arg("--resume");
        }
        c
    };
    let (clean, killed) = (d.join("clean"), d.join("killed"));
    run_ok(&mut merge(&clean, false));
    // Five kills at seeded counts of frames merged (0: while it starts), each resumed.
    let mut rng = ChaCha8Rng::seed_from_u64(44);
    let mut points: Vec<usize> = (0..5).map(|_| rng.random_range(0..N as usize)).collect();
    points.sort();
    let mut cut = 0;
    for (k, &point) in points.iter().enumerate() {
        let mut child = spawn(&mut merge(&killed, k > 0));
        if !kill_when(&mut child, || frames_done(&killed) >= point) {
            cut += 1;
        }
    }
    assert!(cut >= 3, "only {cut} of the 5 kills caught the merge");
    // A folder a merge was cut off in is refused without --resume, naming it.
    if !files(&killed).is_empty() {
        let o = merge(&killed, false).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("--resume"), "{err}");
    }
    run_ok(&mut merge(&killed, true));
    assert_eq!(files(&clean), files(&killed), "the resumed merge differs");
    let _ = std::fs::remove_dir_all(d);
}
