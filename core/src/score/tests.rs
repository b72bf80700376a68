use glam::{DMat3, DVec3};

use super::*;

/// A labelled 20 px square tag `id` with its lower-left corner at (x, y).
fn tag(id: u32, x: f64, y: f64) -> TagLabel {
    let c = [[x, y + 20.0], [x + 20.0, y + 20.0], [x + 20.0, y], [x, y]];
    let mut l = TagLabel::with_corners(id, c, [true; 4]);
    l.center_px = [x + 10.0, y + 10.0];
    l
}

/// The label's own corners and pose as a detection.
fn exact(l: &TagLabel) -> ScoredDetection {
    ScoredDetection {
        id: l.id,
        corners_px: l.corners_px,
        family: None,
        pose_camera: Some(DetectedPose {
            r: DMat3::from_cols_array_2d(&l.pose_camera.r).transpose(),
            t_m: DVec3::from(l.pose_camera.t_m),
        }),
        score: None,
    }
}

fn moved(mut d: ScoredDetection, dx: f64) -> ScoredDetection {
    d.corners_px = d.corners_px.map(|c| [c[0] + dx, c[1]]);
    d
}

/// Scores `frames` (labels and detections) with the default positives.
fn score(frames: &[(Vec<TagLabel>, Vec<ScoredDetection>)]) -> (Vec<TagOutcome>, Summary) {
    let mut tags = Vec::new();
    let mut matches = Vec::new();
    for (i, (labels, dets)) in frames.iter().enumerate() {
        let (t, m) = score_frame(i, labels, &FrameContext::default(), dets);
        tags.extend(t);
        matches.push(m);
    }
    let s = summary(&tags, &matches, &Positives::default(), &[], |_| true);
    (tags, s)
}

fn three_tags() -> Vec<TagLabel> {
    vec![
        tag(1, 10.0, 10.0),
        tag(2, 100.0, 10.0),
        tag(1, 200.0, 100.0),
    ]
}

#[test]
fn the_labels_themselves_score_perfectly() {
    let labels = three_tags();
    let dets = labels.iter().map(exact).collect();
    let (_, s) = score(&[(labels, dets)]);
    assert_eq!((s.labelled, s.found, s.recall), (3, 3, Some(1.0)));
    assert_eq!((s.false_detections, s.wrong_ids, s.duplicates), (0, 0, 0));
    assert_eq!((s.corner_rmse_px, s.corner_p95_px), (Some(0.0), Some(0.0)));
    let t = s.translation_error_m.unwrap();
    let r = s.rotation_error_deg.unwrap();
    assert_eq!((t.n, t.mean, r.mean), (3, 0.0, 0.0));
}

#[test]
fn shifted_corners_move_the_corner_error_by_the_shift() {
    let labels = three_tags();
    let dets = labels.iter().map(|l| moved(exact(l), 1.5)).collect();
    let (_, s) = score(&[(labels.clone(), dets)]);
    assert_eq!(s.recall, Some(1.0));
    assert!((s.corner_rmse_px.unwrap() - 1.5).abs() < 1e-12);
    assert!((s.corner_p95_px.unwrap() - 1.5).abs() < 1e-12);
    // Past the sweep's 3 px the detection no longer lies on its tag: missed, and false.
    let far = labels.iter().map(|l| moved(exact(l), 3.5)).collect();
    let (_, s) = score(&[(labels, far)]);
    assert_eq!((s.found, s.false_detections), (0, 3));
    assert_eq!(s.corner_rmse_px, None);
}

#[test]
fn swapped_dropped_invented_and_doubled_detections_count_as_they_must() {
    let labels = three_tags();
    let mut dets: Vec<ScoredDetection> = labels.iter().map(exact).collect();
    dets[1].id = 7; // a wrong id
    dets.remove(2); // a dropped tag
    let mut invented = exact(&tag(9, 280.0, 200.0));
    invented.pose_camera = None;
    dets.push(invented);
    dets.push(moved(exact(&labels[0]), 0.5)); // the same tag twice
    let (_, s) = score(&[(labels, dets), (three_tags(), Vec::new())]);
    assert_eq!((s.frames, s.labelled, s.found), (2, 6, 1));
    assert_eq!((s.wrong_ids, s.duplicates, s.false_detections), (1, 1, 1));
    assert_eq!(s.false_per_frame, 0.5);
    assert_eq!(s.detections, 4);
    // The duplicate is the farther of the two: the exact one found the tag.
    assert_eq!(s.corner_rmse_px, Some(0.0));
}

#[test]
fn another_family_finds_nothing() {
    let labels = three_tags();
    let mut d = exact(&labels[0]);
    d.family = Some("tag25h9".into());
    let (_, s) = score(&[(labels, vec![d])]);
    assert_eq!((s.found, s.wrong_ids), (0, 1));
}

#[test]
fn tags_outside_the_positives_are_neither_found_nor_false() {
    let mut small = tag(3, 50.0, 150.0);
    small.corners_px = [[50.0, 158.0], [58.0, 158.0], [58.0, 150.0], [50.0, 150.0]];
    small.center_px = [54.0, 154.0];
    let mut partial = tag(4, 300.0, 10.0);
    partial.visible_fraction = 0.5;
    let labels = vec![small, partial];
    let dets = labels.iter().map(exact).collect();
    let (tags, s) = score(&[(labels, dets)]);
    assert_eq!((s.labelled, s.false_detections, s.recall), (0, 0, None));
    // Binned by size, the small one is scored; by visible fraction, the partial one.
    let by_size = bins(&tags, &Positives::default(), Quantity::SizePx);
    assert_eq!(by_size.len(), 1);
    assert_eq!(
        (by_size[0].label.as_str(), by_size[0].found),
        ("[5, 10)", 1)
    );
    let by_vis = bins(&tags, &Positives::default(), Quantity::VisibleFraction);
    assert_eq!(by_vis.len(), 1);
    assert_eq!(by_vis[0].label, "[0.5, 0.75)");
}

#[test]
fn the_centre_is_where_a_perspective_quads_diagonals_cross() {
    // A homography's image of the tag's centre: H (0, 0, 1).
    let h =
        DMat3::from_cols_array_2d(&[[30.0, 2.0, 0.001], [5.0, 25.0, 0.002], [160.0, 120.0, 1.0]]);
    let at = |x: f64, y: f64| {
        let p = h * DVec3::new(x, y, 1.0);
        [p.x / p.z, p.y / p.z]
    };
    let d = ScoredDetection {
        id: 0,
        corners_px: [at(-1.0, 1.0), at(1.0, 1.0), at(1.0, -1.0), at(-1.0, -1.0)],
        family: None,
        pose_camera: None,
        score: None,
    };
    let c = at(0.0, 0.0);
    assert!(d.center_px().distance(glam::DVec2::from(c)) < 1e-9);
}

#[test]
fn a_pose_turned_ten_degrees_and_moved_a_centimetre_measures_so() {
    let l = tag(1, 10.0, 10.0);
    let mut d = exact(&l);
    let p = d.pose_camera.as_mut().unwrap();
    p.r *= DMat3::from_rotation_z(10f64.to_radians());
    p.t_m += DVec3::new(0.0, 0.01, 0.0);
    let (_, s) = score(&[(vec![l], vec![d])]);
    assert!((s.rotation_error_deg.unwrap().mean - 10.0).abs() < 1e-9);
    assert!((s.translation_error_m.unwrap().mean - 0.01).abs() < 1e-12);
}

#[test]
fn requirements_parse_measure_and_gate() {
    let mut labels = three_tags();
    labels[2].blur_px = 5.0;
    let dets = vec![exact(&labels[0]), moved(exact(&labels[1]), 1.0)];
    let (tags, _) = score(&[(labels.clone(), dets.clone())]);
    let (_, m) = score_frame(0, &labels, &FrameContext::default(), &dets);
    let frames = [m];
    let p = Positives::default();
    let eval = |text: &str| {
        let r = Requirement::parse(text).unwrap();
        let v = r.measure(&tags, &frames, &p);
        (v, r.met_by(v))
    };
    assert_eq!(eval("recall >= 0.6"), (Some(2.0 / 3.0), true));
    assert_eq!(eval("recall[blur_px<2]>=0.95"), (Some(1.0), true));
    assert_eq!(eval("recall[blur_px>=2]>0"), (Some(0.0), false));
    let rmse = eval("corner_rmse_px<=0.5").0.unwrap();
    assert!((rmse - (0.5f64).sqrt()).abs() < 1e-12, "{rmse}");
    assert!(!eval("corner_rmse_px<=0.5").1);
    assert_eq!(eval("false_per_frame==0"), (Some(0.0), true));
    // Nothing to measure: never met.
    assert_eq!(eval("recall[distance_m>5]>=0"), (None, false));
    assert_eq!(eval("recall[lighting==unknown]>=0.5").0, Some(2.0 / 3.0));
}

#[test]
fn bad_requirements_get_one_line_each() {
    for (text, says) in [
        ("recal>=0.8", "unknown metric `recal`"),
        ("recall[blur<2]>=0.9", "unknown quantity `blur`"),
        ("recall>=", "the bound `` is not a finite number"),
        ("recall 0.8", "no comparison"),
        ("recall[blur_px<2>=0.9", "without its `]`"),
        ("false_per_frame[blur_px<2]<=1", "takes no [filter]"),
        ("recall[lighting<3]>=1", "compare it with == or !="),
        ("recall[blur_px<x]>=1", "`x` is not a number"),
    ] {
        let e = Requirement::parse(text).unwrap_err().to_string();
        assert!(e.starts_with(&format!("--require `{text}`")), "{e}");
        assert!(e.contains(says), "{text}: {e}");
        assert!(!e.contains('\n'));
    }
    // Control characters come out escaped: the message stays one line (fuzz target
    // `require_expr`, fuzz/corpus/require_expr/newline-in-value).
    for (text, says) in [
        ("f\0\n1", "--require `f\\u{0}\\n1`: unknown metric `f`"),
        ("recall[blur_px<1\n2]>=1", "`1\\n2` is not a number"),
    ] {
        let e = Requirement::parse(text).unwrap_err().to_string();
        assert!(e.contains(says), "{text:?}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

#[test]
fn a_detection_line_holds_one_detection_and_nothing_after_it() {
    let one = r#"{"image": "a.png", "id": 4, "corners_px": [[1, 2], [3, 2], [3, 0], [1, 0]]}"#;
    let (image, frame, d) = parse_detection_line(one, 0.0).unwrap();
    assert_eq!((image.as_deref(), frame, d.id), (Some("a.png"), None, 4));
    assert_eq!(
        d.corners_px[0],
        [1.5, 2.5],
        "OpenCV's pixel centres moved by half a pixel"
    );
    let two = format!("{one} {one}");
    let e = parse_detection_line(&two, 0.5).unwrap_err();
    assert!(e.contains("one detection a line"), "{e}");
    assert!(parse_detection_line(&format!("{one}   "), 0.5).is_ok());
}

#[test]
fn a_key_with_an_escaped_newline_keeps_the_error_on_one_line() {
    let line = r#"{"id": 1, "corners_px": [[1, 2], [3, 4], [5, 6], [7, 8]], "pose_camera": {"t_m": [0, 0, 1], "a\nb": 1}}"#;
    let e = parse_detection_line(line, 0.5).unwrap_err();
    assert!(!e.contains('\n') && e.contains(r"a\nb"), "{e}");
}
