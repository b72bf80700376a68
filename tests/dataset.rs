//! `swarmcam dataset` end to end (issue 5): the same bytes whatever the jobs and shards, a
//! killed run resumed to the same dataset, a COCO file that pycocotools reads and agrees with
//! the label files, and bad input refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{files, frames_done, reference_python, run_ok, swarmcam};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmcam-ds-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn dataset(out: &Path, count: u32, extra: &[&str]) -> Command {
    let mut c = swarmcam();
    c.args(["dataset", "--out"])
        .arg(out)
        .args(["--count", &count.to_string(), "--seed", "11", "--quiet"])
        .args(extra);
    c
}

const COUNT: u32 = 12;

/// One job, two jobs, and two shards merged: the same files, byte for byte (the manifest and
/// the COCO file included); the shards' frame files are the unsharded ones.
#[test]
fn issue_5_same_bytes_whatever_the_jobs_and_shards() {
    let one = temp_dir("one");
    let two = temp_dir("two");
    let (s0, s1, merged) = (temp_dir("s0"), temp_dir("s1"), temp_dir("merged"));
    run_ok(&mut dataset(&one, COUNT, &["--jobs", "1"]));
    run_ok(&mut dataset(&two, COUNT, &["--jobs", "2"]));
    run_ok(&mut dataset(&s0, COUNT, &["--shard", "0/2"]));
    run_ok(&mut dataset(&s1, COUNT, &["--shard", "1/2", "--jobs", "1"]));
    let a = files(&one);
    // Images, labels, coco.json, manifest.json, preview.png.
    assert_eq!(a.len(), 2 * COUNT as usize + 3, "{:?}", a.keys());
    assert_eq!(a, files(&two), "--jobs 2 differs from --jobs 1");
    // Each shard holds its contiguous half, identical to the unsharded frames.
    let (f0, f1) = (files(&s0), files(&s1));
    for (rel, data) in f0.iter().chain(&f1) {
        if rel.starts_with("images/") || rel.starts_with("labels/") {
            assert_eq!(Some(data), a.get(rel), "{rel} differs in a shard");
        }
    }
    assert!(
        f0.contains_key("images/frame_000005.png") && !f0.contains_key("images/frame_000006.png")
    );
    run_ok(
        swarmcam()
            .args(["dataset", "merge"])
            .arg(&s1)
            .arg(&s0)
            .arg("--out")
            .arg(&merged)
            .arg("--quiet"),
    );
    assert_eq!(
        a,
        files(&merged),
        "the merged shards differ from the unsharded run"
    );
    // Merging a half alone is refused: frames are missing.
    let o = swarmcam()
        .args(["dataset", "merge"])
        .arg(&s0)
        .arg("--out")
        .arg(temp_dir("half"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("frame 6"), "{err}");
    for d in [one, two, s0, s1, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A run killed part-way leaves no partial file under a final name; `--resume` removes its
/// temporaries, re-makes a damaged frame and the missing ones, and the result is exactly the
/// dataset an uninterrupted run makes.
#[test]
fn issue_5_kill_and_resume() {
    const N: u32 = 24;
    let clean = temp_dir("clean");
    run_ok(&mut dataset(&clean, N, &["--jobs", "1"]));
    let killed = temp_dir("killed");
    let mut child = dataset(&killed, N, &["--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let count_labels = || frames_done(&killed);
    let t0 = Instant::now();
    while count_labels() < 3 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = count_labels();
    assert!(
        (3..N as usize).contains(&done),
        "the run was not caught part-way ({done} frames)"
    );
    assert!(!killed.join("manifest.json").exists());
    // Every frame with a label file is whole: its image matches the clean run.
    let clean_files = files(&clean);
    for (rel, data) in files(&killed) {
        let name = Path::new(&rel).file_name().unwrap().to_string_lossy();
        if name.starts_with('.') {
            continue; // a temporary: resume removes it
        }
        if rel.starts_with("labels/") {
            assert_eq!(Some(&data), clean_files.get(&rel), "{rel}");
        }
    }
    // Damage one finished frame and leave a stray temporary, as a crash might.
    std::fs::write(killed.join("images/frame_000001.png"), b"not a png").unwrap();
    std::fs::write(killed.join("images/.frame_000009.png.tmp1"), b"partial").unwrap();
    // Without --resume the folder is refused.
    let o = dataset(&killed, N, &[]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--resume"), "{err}");
    let out = run_ok(swarmcam().args(["dataset", "--out"]).arg(&killed).args([
        "--count",
        &N.to_string(),
        "--seed",
        "11",
        "--resume",
        "--jobs",
        "2",
    ]));
    assert!(out.contains("kept"), "{out}");
    assert_eq!(clean_files, files(&killed), "the resumed dataset differs");
    // Resuming with another seed is refused, naming a frame.
    let o = swarmcam()
        .args(["dataset", "--out"])
        .arg(&killed)
        .args(["--count", &N.to_string(), "--seed", "12", "--resume"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("frame_000000.json"),
        "{err}"
    );
    for d in [clean, killed] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A tmpfs mounted for one test, unmounted when dropped.
struct SmallDisk(PathBuf);

impl SmallDisk {
    /// A `size`-limited tmpfs at a fresh folder, or `None` where this process may not mount
    /// (not root, or a container without the capability).
    fn mount(name: &str, size: &str) -> Option<Self> {
        let dir = temp_dir(name);
        std::fs::create_dir_all(&dir).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(SmallDisk(dir))
    }

    fn resize(&self, size: &str) {
        let ok = Command::new("mount")
            .args(["-o", &format!("remount,size={size}")])
            .arg(&self.0)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "remount {}", self.0.display());
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A full disk: the run stops with one line naming the file and the reason, leaves no
/// temporaries and no manifest, every frame it kept is whole; with room again, `--resume`
/// finishes the same dataset as a clean run. Needs to mount a small tmpfs (root, as in CI);
/// where that is not allowed the test says so and checks nothing.
#[test]
fn issue_5_full_disk() {
    const N: u32 = 8;
    let Some(disk) = SmallDisk::mount("fulldisk", "300k") else {
        eprintln!("issue_5_full_disk: cannot mount a tmpfs here; not checked");
        return;
    };
    let clean = temp_dir("fulldisk-clean");
    run_ok(&mut dataset(&clean, N, &["--jobs", "1"]));
    let out = disk.0.join("ds");
    let o = dataset(&out, N, &["--jobs", "1"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a 300 kB disk held the dataset");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("No space left") && err.contains(&out.display().to_string()),
        "{err}"
    );
    let kept = files(&out);
    assert!(!kept.contains_key("manifest.json"));
    assert!(
        kept.keys().any(|k| k.starts_with("labels/")),
        "no frame fitted: {:?}",
        kept.keys()
    );
    let clean_files = files(&clean);
    for (rel, data) in &kept {
        let name = Path::new(rel).file_name().unwrap().to_string_lossy();
        assert!(!name.starts_with('.'), "a temporary was left: {rel}");
        assert_eq!(Some(data), clean_files.get(rel), "{rel} is not whole");
    }
    disk.resize("50m");
    run_ok(&mut dataset(&out, N, &["--resume"]));
    assert_eq!(clean_files, files(&out), "the resumed dataset differs");
    let _ = std::fs::remove_dir_all(clean);
}

/// The COCO file through pycocotools (the reference reader, installed by `scripts/test` into a
/// virtualenv): images, annotation counts per label file, segmentations against their areas,
/// and a bbox AP of 1 for the annotations scored against themselves. Also the EXR folder and
/// the progress lines when standard error is not a terminal.
#[test]
fn issue_5_coco_reads_in_pycocotools() {
    let python = reference_python();
    let dir = temp_dir("coco");
    let config = dir.with_extension("toml");
    // Aim every pose at cubes and use the home plate's arena centre often: plenty of tags. A
    // webcam exposing no shorter than 1.5 ms (the labels come from the scene, not the detector).
    // One or two other rovers a frame: their masks through pycocotools too.
    std::fs::write(
        &config,
        "[rover]\naim_fraction = 1.0\n[camera]\nmin_exposure_ms = 1.5\n\
         [other_rovers]\ncount = [1, 2]\n",
    )
    .unwrap();
    let o = swarmcam()
        .args(["dataset", "--out"])
        .arg(&dir)
        .args(["--count", "10", "--seed", "4", "--exr", "--config"])
        .arg(&config)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("dataset: 10/10 frames"),
        "no progress line: {err}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("frames/s"));
    assert!(dir.join("exr/frame_000009.exr").exists());
    for i in 0..10 {
        let path = dir.join(format!("labels/frame_{i:06}.json"));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(v["scenario"]["min_exposure_ms"], 1.5, "{}", path.display());
        let exposure = v["shot"]["exposure_s"].as_f64().unwrap();
        assert!(exposure >= 0.0015, "{}: {exposure}", path.display());
    }
    let check = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/coco_check.py");
    let o = Command::new(&python).arg(check).arg(&dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "pycocotools: {stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let last = stdout.lines().last().unwrap_or("");
    assert!(last.starts_with("coco ok: 10 images"), "{stdout}");
    let annotations: usize = last.split_whitespace().nth(4).unwrap().parse().unwrap();
    assert!(annotations > 10, "{last}");
    let rovers: usize = last
        .split_whitespace()
        .nth(6)
        .unwrap()
        .trim_start_matches('(')
        .parse()
        .unwrap();
    assert!(rovers > 0, "no rover in view in ten frames: {last}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&config);
}

/// A dataset through the colour webcam (issue 21), the default camera, indoor light drawn
/// from 3,000 to 4,500 K; every frame records both, the frames are the
/// same bytes for one job and two, and pycocotools reads its COCO file.
#[test]
fn issue_21_a_colour_dataset() {
    let python = reference_python();
    let config = temp_dir("colour").with_extension("toml");
    std::fs::write(
        &config,
        "[light]\npresets = [\"indoor\"]\n\
         indoor_colour_temperature_k = [3000.0, 4500.0]\n[rover]\naim_fraction = 1.0\n",
    )
    .unwrap();
    let config_arg = config.to_str().unwrap();
    let mut runs = Vec::new();
    for jobs in ["1", "2"] {
        let dir = temp_dir(&format!("colour-{jobs}"));
        run_ok(&mut dataset(
            &dir,
            6,
            &["--config", config_arg, "--jobs", jobs],
        ));
        runs.push(dir);
    }
    let (a, b) = (files(&runs[0]), files(&runs[1]));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (name, bytes) in &a {
        if name.ends_with(".png") {
            assert!(bytes == &b[name], "{name} differs between one job and two");
        }
    }
    let mut temperatures = Vec::new();
    for i in 0..6 {
        let path = runs[0].join(format!("labels/frame_{i:06}.json"));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(v["scenario"]["camera"], "swarmie", "{}", path.display());
        let k = v["scenario"]["ambient_colour_temperature_k"]
            .as_f64()
            .unwrap();
        assert!((3000.0..=4500.0).contains(&k), "{}: {k} K", path.display());
        temperatures.push(k);
    }
    assert!(temperatures
        .iter()
        .any(|k| (k - temperatures[0]).abs() > 1.0));
    let check = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/coco_check.py");
    let o = Command::new(&python)
        .arg(check)
        .arg(&runs[0])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "pycocotools: {stdout}");
    for dir in runs {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_file(&config);
}

/// Bad input: one line naming the value, a non-zero exit, nothing written.
#[test]
fn issue_5_bad_input() {
    let dir = temp_dir("bad");
    let config = dir.with_extension("toml");
    std::fs::write(&config, "[rover]\nspeed_mps = [0.5, 0.1]\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--count".into(), "0".into()], "--count 0"),
        (
            vec!["--count".into(), "3".into(), "--shard".into(), "2/2".into()],
            "--shard",
        ),
        (
            vec!["--count".into(), "3".into(), "--jobs".into(), "0".into()],
            "--jobs",
        ),
        (
            vec![
                "--count".into(),
                "3".into(),
                "--config".into(),
                config.display().to_string(),
            ],
            "rover.speed_mps",
        ),
        (
            vec![
                "--count".into(),
                "3".into(),
                "--config".into(),
                "/nonexistent.toml".into(),
            ],
            "/nonexistent.toml",
        ),
    ];
    for (args, mention) in cases {
        let o = swarmcam()
            .args(["dataset", "--out"])
            .arg(&dir)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(
            lines.len() == 1 && lines[0].contains(mention) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        assert!(!dir.exists(), "{args:?} created {}", dir.display());
    }
    // An unwritable place.
    let o = swarmcam()
        .args(["dataset", "--out", "/proc/swarmcam-dataset", "--count", "2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("/proc/swarmcam-dataset"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    let _ = std::fs::remove_file(&config);
}
