//! What a newcomer sees first (issue 40): labels drawn on frames (`overlay`, `render
//! --overlay`), `read` in every tag's label against `swarmcam detect`, the dataset's table and
//! preview, the quick start's contact sheet, and no false alarm from Vulkan's loader.

use std::path::Path;

use glam::DVec2;
use serde_json::Value;

use swarmcam_app::overlay::{legend_height, MASK_TINT, NOT_READ, READ, ROVER};

use crate::cli::fails_cleanly;
use crate::common::{files, run_ok, swarmcam, temp_dir};

fn dir(name: &str) -> std::path::PathBuf {
    temp_dir("front", name)
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn corners(v: &Value) -> [DVec2; 4] {
    let c = v.as_array().unwrap();
    [0, 1, 2, 3].map(|k| DVec2::new(c[k][0].as_f64().unwrap(), c[k][1].as_f64().unwrap()))
}

/// `swarmcam detect --json` on `image`: (id, corners) of each detection.
fn detect(image: &Path) -> Vec<(u64, [DVec2; 4])> {
    let out = run_ok(swarmcam().arg("detect").arg(image).arg("--json"));
    let v: Value = serde_json::from_str(&out).unwrap();
    v["detections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| (d["id"].as_u64().unwrap(), corners(&d["corners_px"])))
        .collect()
}

/// Whether `detections` hold tag `label`: its id, every corner within 2 px of the label's
/// (the definition of `read`, restated here from the issue, not from the library).
fn detected(label: &Value, detections: &[(u64, [DVec2; 4])]) -> bool {
    let c = corners(&label["corners_px"]);
    let id = label["id"].as_u64().unwrap();
    detections
        .iter()
        .any(|(i, d)| *i == id && (0..4).all(|k| d[k].distance(c[k]) <= 2.0))
}

/// The tags of a label file (or a dataset's label file) and how many of them `read`.
fn tags(labels: &Value) -> &Vec<Value> {
    labels["tags"].as_array().unwrap()
}

/// Checks every tag's `read` in `labels` against `swarmcam detect` on `image`: (tags, read).
fn check_read(image: &Path, labels: &Value) -> (usize, usize) {
    let found = detect(image);
    let mut read = 0;
    for t in tags(labels) {
        let r = t["read"].as_bool().expect("a `read` in every tag's label");
        assert_eq!(
            r,
            detected(t, &found),
            "{}: tag {} at {:?}: read {r} but detect says otherwise ({found:?})",
            image.display(),
            t["id"],
            t["corners_px"]
        );
        assert_eq!(t["decision_margin"].is_f64(), r, "{t}");
        read += usize::from(r);
    }
    (tags(labels).len(), read)
}

/// `render` of `scene` from the origin into (image, labels, overlay), with `extra` flags.
fn render_overlaid(scene: &Path, (png, labels, drawn): (&Path, &Path, &Path), extra: &[&str]) {
    run_ok(
        swarmcam()
            .args(["render", "--pose", "0,0,0", "--scene"])
            .arg(scene)
            .arg("--out")
            .arg(png)
            .arg("--labels")
            .arg(labels)
            .arg("--overlay")
            .arg(drawn)
            .args(extra),
    );
}

/// The overlay's quads lie on the labelled corners: at each corner inside the image and at the
/// middle of each side, the pixel (or a neighbour, for the line's rounding) has the colour of
/// the tag's `read`; far from every tag the overlay is the frame, scaled. `overlay` on the
/// files gives `render --overlay`'s bytes.
#[test]
fn issue_40_overlay_quads_lie_on_the_labelled_corners() {
    let d = dir("overlay");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cube_0_3m.toml");
    let s = 3u32;
    let mut seen = [false; 2];
    // Indoors the cube's tags are read; in the midday sun it is washed out and none is.
    for lighting in ["indoor", "midday-sun"] {
        let png = d.join(format!("{lighting}.png"));
        let (labels, drawn) = (
            png.with_extension("json"),
            d.join(format!("{lighting}-o.png")),
        );
        render_overlaid(
            &scene,
            (&png, &labels, &drawn),
            &["--lighting", lighting, "--overlay-scale", "3"],
        );
        let again = d.join("again.png");
        run_ok(
            swarmcam()
                .arg("overlay")
                .arg(&png)
                .arg(&labels)
                .arg("--out")
                .arg(&again)
                .args(["--overlay-scale", "3"]),
        );
        assert_eq!(
            std::fs::read(&drawn).unwrap(),
            std::fs::read(&again).unwrap()
        );
        let frame = image::open(&png).unwrap().to_rgb8();
        let over = image::open(&drawn).unwrap().to_rgb8();
        assert_eq!(
            over.dimensions(),
            (320 * s, 240 * s + legend_height(s)),
            "the image scaled 3x, the legend below"
        );
        let l = json(&labels);
        assert!(tags(&l).len() >= 2, "the cube shows its faces");
        for t in tags(&l) {
            let read = t["read"].as_bool().unwrap();
            seen[usize::from(read)] = true;
            let want = if read { READ } else { NOT_READ };
            let want = image::Rgb([want.0, want.1, want.2]);
            let c = corners(&t["corners_px"]);
            for p in (0..4).flat_map(|k| [c[k], (c[k] + c[(k + 1) % 4]) / 2.0]) {
                let q = p * s as f64;
                let (x, y) = (q.x.floor() as i64, q.y.floor() as i64);
                let hit = (-1..=1).any(|dy| {
                    (-1..=1).any(|dx| *over.get_pixel((x + dx) as u32, (y + dy) as u32) == want)
                });
                assert!(
                    hit,
                    "{lighting}: tag {} at {p}: no line of its colour near ({x}, {y})",
                    t["face"]
                );
            }
        }
        // The bottom rows show the floor only: the frame, each pixel 3 x 3.
        for y in 200..240 {
            for x in (0..320).step_by(7) {
                let (a, b) = (over.get_pixel(x * s + 1, y * s + 2), frame.get_pixel(x, y));
                assert_eq!(a, b, "{lighting}: ({x}, {y})");
            }
        }
    }
    assert_eq!(seen, [true, true], "tags read and not: both colours tested");
    let _ = std::fs::remove_dir_all(d);
}

/// Another rover's mask is tinted towards the rover colour, pixel by pixel (its run-length
/// mask decoded here), and its box drawn in that colour.
#[test]
fn issue_40_overlay_draws_the_other_rovers() {
    let d = dir("rover");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rover_in_view.toml");
    let (png, labels, drawn) = (d.join("r.png"), d.join("r.json"), d.join("r-o.png"));
    render_overlaid(
        &scene,
        (&png, &labels, &drawn),
        &["--overlay-scale", "1", "--no-legend"],
    );
    let frame = image::open(&png).unwrap().to_rgb8();
    let over = image::open(&drawn).unwrap().to_rgb8();
    assert_eq!(over.dimensions(), frame.dimensions());
    let l = json(&labels);
    let rover = &l["rovers"][0];
    let (w, h) = (320usize, 240usize);
    let mut mask = vec![false; w * h];
    let mut at = 0usize;
    for (k, run) in rover["mask"]["counts"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let run = run.as_u64().unwrap() as usize;
        for j in at..at + run {
            // Column by column.
            mask[(j % h) * w + j / h] = k % 2 == 1;
        }
        at += run;
    }
    let b = rover["bbox_px"].as_array().unwrap();
    let b: Vec<f64> = b.iter().map(|v| v.as_f64().unwrap()).collect();
    let tint = |a: u8, c: u8| (a as f64 + (c as f64 - a as f64) * MASK_TINT).round() as u8;
    let (mut tinted, mut inner) = (0, 0);
    for y in (b[1] as usize + 3)..((b[1] + b[3]) as usize - 3) {
        for x in (b[0] as usize + 3)..((b[0] + b[2]) as usize - 3) {
            let (f, o) = (
                frame.get_pixel(x as u32, y as u32),
                over.get_pixel(x as u32, y as u32),
            );
            if mask[y * w + x] {
                inner += 1;
                let want = [
                    tint(f[0], ROVER.0),
                    tint(f[1], ROVER.1),
                    tint(f[2], ROVER.2),
                ];
                if o.0 == want {
                    tinted += 1;
                }
            }
        }
    }
    assert!(inner > 500, "the rover shows: {inner} pixels");
    assert!(
        tinted * 10 >= inner * 9,
        "{tinted} of the mask's {inner} pixels inside its box tinted"
    );
    // The box's left edge, below its caption.
    let (x0, y_mid) = (b[0] as u32, (b[1] + b[3] * 0.75) as u32);
    let edge = (x0.saturating_sub(1)..=x0 + 1)
        .any(|x| over.get_pixel(x, y_mid).0 == [ROVER.0, ROVER.1, ROVER.2]);
    assert!(edge, "no box edge at x {x0}");
    let _ = std::fs::remove_dir_all(d);
}

/// `read` agrees with `swarmcam detect` on the same frame, tag by tag, over a seeded dataset
/// of mixed lighting and blur; COCO carries it; and every tag of a white sunny frame is unread.
#[test]
fn issue_40_read_agrees_with_detect() {
    let d = dir("read");
    let out = d.join("ds");
    let stdout = run_ok(swarmcam().args(["dataset", "--out"]).arg(&out).args([
        "--count",
        "10",
        "--seed",
        "3",
        "--formats",
        "coco,yolo",
    ]));
    let (mut all, mut read) = (0, 0);
    let mut lightings = std::collections::BTreeSet::new();
    let mut blurred = 0;
    for i in 0..10 {
        let l = json(&out.join(format!("labels/frame_{i:06}.json")));
        lightings.insert(l["scenario"]["lighting"].as_str().unwrap().to_string());
        blurred += usize::from(l["shot"]["blur_px"].as_f64().unwrap() >= 0.5);
        let (n, r) = check_read(&out.join(l["frame"]["image"].as_str().unwrap()), &l);
        all += n;
        read += r;
    }
    assert!(
        lightings.len() >= 2 && blurred >= 2,
        "{lightings:?}, {blurred} blurred"
    );
    assert!(
        read > 0 && read < all,
        "{read} of {all} read: both kinds tested"
    );
    // COCO's annotations carry it.
    let coco = json(&out.join("coco.json"));
    let coco_read = coco["annotations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["read"].as_bool() == Some(true))
        .count();
    assert_eq!(coco_read as u64, table_all(&out)["read"].as_u64().unwrap());
    assert!(stdout.contains("read%"), "{stdout}");

    // The default arena's sun at the fitted floor: white, and nothing read.
    let (png, labels) = (d.join("sun.png"), d.join("sun.json"));
    run_ok(
        swarmcam()
            .args(["render", "--pose", "1.308,0,180", "--out"])
            .arg(&png)
            .arg("--labels")
            .arg(&labels),
    );
    let img = image::open(&png).unwrap().to_luma8();
    let white = img.pixels().filter(|p| p.0[0] >= 250).count();
    assert!(white > img.len() * 9 / 10, "the sunny view is white");
    let l = json(&labels);
    assert!(!tags(&l).is_empty());
    assert_eq!(check_read(&png, &l).1, 0);
    assert!(tags(&l).iter().all(|t| t["read"] == false));
    let _ = std::fs::remove_dir_all(d);
}

/// The manifest's table of a dataset folder, its `all` row.
fn table_all(out: &Path) -> Value {
    json(&out.join("manifest.json"))["table"]["all"].clone()
}

/// The manifest's table sums to the frame and tag counts; preview.png is the 16-frame mosaic,
/// recorded in the manifest; `--no-preview` leaves it out; a merge of shards has the same
/// table and preview.
#[test]
fn issue_40_the_dataset_shows_itself() {
    let d = dir("table");
    let out = d.join("ds");
    let stdout = run_ok(
        swarmcam()
            .args(["dataset", "--out"])
            .arg(&out)
            .args(["--count", "20", "--seed", "5"]),
    );
    let m = json(&out.join("manifest.json"));
    let table = &m["table"];
    let rows = table["by_lighting"].as_object().unwrap();
    let sum = |key: &str| rows.values().map(|r| r[key].as_u64().unwrap()).sum::<u64>();
    let all = &table["all"];
    assert_eq!(sum("frames"), 20);
    assert_eq!(all["frames"], 20);
    let blur = &all["blur"];
    let blur_sum: u64 = ["none", "light", "heavy"]
        .iter()
        .map(|k| blur[k].as_u64().unwrap())
        .sum();
    assert_eq!(blur_sum, 20);
    // Tags: the COCO annotations of tags; read: those the labels say were read.
    let coco = json(&out.join("coco.json"));
    let tag_annotations: Vec<&Value> = coco["annotations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a.get("tag_id").is_some())
        .collect();
    assert_eq!(sum("tags"), tag_annotations.len() as u64);
    assert_eq!(all["tags"], tag_annotations.len() as u64);
    let read = tag_annotations.iter().filter(|a| a["read"] == true).count();
    assert_eq!(sum("read"), read as u64);
    // Each frame in its row: lighting from its scenario, blur class from its shot.
    let mut frames_by = std::collections::BTreeMap::<String, u64>::new();
    for i in 0..20 {
        let l = json(&out.join(format!("labels/frame_{i:06}.json")));
        *frames_by
            .entry(l["scenario"]["lighting"].as_str().unwrap().into())
            .or_default() += 1;
    }
    for (k, n) in &frames_by {
        assert_eq!(rows[k]["frames"].as_u64(), Some(*n), "{k}");
    }
    // Printed, with the totals' row.
    let total_line = stdout
        .lines()
        .find(|l| l.starts_with("all "))
        .unwrap_or_else(|| panic!("no totals row: {stdout}"));
    let numbers: Vec<u64> = total_line
        .split_whitespace()
        .skip(1)
        .take(6)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(
        numbers,
        vec![
            20,
            blur["none"].as_u64().unwrap(),
            blur["light"].as_u64().unwrap(),
            blur["heavy"].as_u64().unwrap(),
            tag_annotations.len() as u64,
            read as u64
        ]
    );
    // The preview: 16 panels of 320 x 240 in 4 columns, recorded with its hash.
    let preview = image::open(out.join("preview.png")).unwrap().to_rgb8();
    assert!(
        preview.width() >= 4 * 320 && preview.height() >= 4 * 240,
        "{:?}",
        preview.dimensions()
    );
    assert!(m["files"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f["path"] == "preview.png"));
    // Without it.
    let bare = d.join("bare");
    run_ok(swarmcam().args(["dataset", "--out"]).arg(&bare).args([
        "--count",
        "20",
        "--seed",
        "5",
        "--no-preview",
        "--quiet",
    ]));
    assert!(!bare.join("preview.png").exists());
    assert_eq!(json(&bare.join("manifest.json"))["table"], *table);
    // Shards merged: the same table and preview.
    let (s0, s1, merged) = (d.join("s0"), d.join("s1"), d.join("merged"));
    for (s, shard) in [(&s0, "0/2"), (&s1, "1/2")] {
        run_ok(
            swarmcam()
                .args(["dataset", "--out"])
                .arg(s)
                .args(["--count", "20", "--seed", "5", "--quiet", "--shard", shard]),
        );
    }
    run_ok(
        swarmcam()
            .args(["dataset", "merge"])
            .arg(&s0)
            .arg(&s1)
            .arg("--out")
            .arg(&merged),
    );
    let (a, b) = (files(&out), files(&merged));
    assert_eq!(a.get("preview.png"), b.get("preview.png"));
    assert_eq!(json(&merged.join("manifest.json"))["table"], *table);
    let _ = std::fs::remove_dir_all(d);
}

/// The contact sheet: twelve captioned panels (the six conditions of the pile, then the start
/// views in the arena's sun and indoors), each panel's read count what `detect` reads on its
/// frame against its labels.
#[test]
fn issue_40_the_contact_sheet() {
    let d = dir("sheet");
    let sheet = d.join("contact-sheet.png");
    let stdout = run_ok(swarmcam().arg("contact-sheet").arg("--out").arg(&sheet));
    let index = json(&d.join("contact-sheet.json"));
    let panels = index["panels"].as_array().unwrap();
    let names: Vec<&str> = panels.iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(
        &names[..6],
        [
            "indoor",
            "overcast",
            "midday-sun",
            "midday-sun-polarizer",
            "turning-60",
            "driving-0.3"
        ]
    );
    assert_eq!(names.len(), 12, "{names:?}");
    assert_eq!(panels[4]["turn_degps"], 60.0);
    assert_eq!(panels[5]["speed_mps"], 0.3);
    assert_eq!(panels[3]["polarizer"], true);
    for p in panels {
        let image = d.join(p["image"].as_str().unwrap());
        let labels = json(&d.join(p["labels"].as_str().unwrap()));
        let shown: Vec<&Value> = tags(&labels)
            .iter()
            .filter(|t| t["bbox_px"][2].as_f64().unwrap() > 0.0)
            .collect();
        let found = detect(&image);
        let read = shown.iter().filter(|t| detected(t, &found)).count();
        assert_eq!(p["read"].as_u64(), Some(read as u64), "{}", p["name"]);
        assert_eq!(
            p["tags"].as_u64(),
            Some(shown.len() as u64),
            "{}",
            p["name"]
        );
        let line = stdout
            .lines()
            .find(|l| l.starts_with(p["name"].as_str().unwrap()))
            .unwrap();
        assert!(line.contains(&format!("{read} of")), "{line}");
    }
    // Indoors the near tags are read; at noon the sun washes the start views out.
    assert!(panels[0]["read"].as_u64().unwrap() >= 2);
    assert!(panels[6..9].iter().all(|p| p["read"] == 0));
    let img = image::open(&sheet).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w >= 3 * 320 && h >= 4 * 240, "{w} x {h}");
    let _ = std::fs::remove_dir_all(d);
}

/// Bad input to `overlay`: one line each, naming the file, and no output.
#[test]
fn issue_40_bad_overlay_input() {
    let d = dir("bad");
    let (png, labels) = (d.join("a.png"), d.join("a.json"));
    run_ok(
        swarmcam()
            .args([
                "render",
                "--pose",
                "0.8,-3.05,90",
                "--lighting",
                "indoor",
                "--out",
            ])
            .arg(&png)
            .arg("--labels")
            .arg(&labels),
    );
    let out = d.join("o.png");
    let overlay = |image: &Path, labels: &Path| {
        let mut c = swarmcam();
        c.arg("overlay")
            .arg(image)
            .arg(labels)
            .arg("--out")
            .arg(&out);
        c
    };
    let missing = d.join("missing.json");
    fails_cleanly(&mut overlay(&png, &missing), &out, "missing.json");
    let corrupt = d.join("corrupt.json");
    std::fs::write(&corrupt, b"{\"tags\": [").unwrap();
    fails_cleanly(&mut overlay(&png, &corrupt), &out, "corrupt.json");
    let other = d.join("other.json");
    std::fs::write(&other, b"{\"detections\": []}\n").unwrap();
    fails_cleanly(&mut overlay(&png, &other), &out, "other.json");
    let small = d.join("small.png");
    image::RgbImage::new(160, 120).save(&small).unwrap();
    fails_cleanly(&mut overlay(&small, &labels), &out, "160 x 120");
    let not_png = d.join("not.png");
    std::fs::write(&not_png, b"no image").unwrap();
    fails_cleanly(&mut overlay(&not_png, &labels), &out, "not.png");
    let mut c = overlay(&png, &labels);
    c.args(["--overlay-scale", "0"]);
    fails_cleanly(&mut c, &out, "--overlay-scale");
    let _ = std::fs::remove_dir_all(d);
}

/// Run without XDG_RUNTIME_DIR (a root shell, a container, CI), a dataset run (one Vulkan
/// instance a job) prints nothing that says "error".
#[test]
fn issue_40_no_false_alarm_without_xdg_runtime_dir() {
    let d = dir("xdg");
    for value in [None, Some("relative/dir"), Some("/no/such/folder")] {
        let mut c = swarmcam();
        c.args(["dataset", "--count", "2", "--jobs", "2", "--quiet", "--out"])
            .arg(d.join(format!(
                "ds-{}",
                value.is_some() as u8 + value.map_or(0, str::len) as u8
            )));
        match value {
            None => c.env_remove("XDG_RUNTIME_DIR"),
            Some(v) => c.env("XDG_RUNTIME_DIR", v),
        };
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert!(!err.to_lowercase().contains("error"), "{value:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(d);
}
