//! The arena's surfaces (issue 21, item 3): the floors' procedural textures as the camera
//! renders them, the walls' finishes, scene keys and bad input.

use swarmcam_core::scene::{texture_mean, GroundMaterial, GROUND_MATERIALS, GROUND_TEXELS};
use swarmcam_core::{CameraModel, Pose2};

use crate::common::{renderer, scene, swarmcam, temp_dir};

/// Indoors under 300 lux of diffuse white light (as the camera without a colour filter sees
/// it), a Lambertian floor of albedo a has radiance a E / pi: the rendered floor of every
/// material, over the lower half of a view looking
/// down it, has its texture's mean albedo in each channel, plus the same grey Fresnel sheen
/// (a few per cent of E / pi) in all three.
#[test]
fn issue_21_each_floor_renders_at_its_albedo_and_colour() {
    let r = renderer();
    let cam = CameraModel::swarmie_rgb();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    for g in GROUND_MATERIALS {
        let s = scene(&format!(
            "[ground]\nmaterial = \"{}\"\nseed = 5\n",
            g.name()
        ));
        let gpu = r.upload_scene(&s).unwrap();
        let t = r.target(&cam).unwrap();
        let mut shot = swarmcam_renderer::Shot::still(&s, &cam, pose);
        shot.hdr = true;
        shot.sensor = shot.sensor.noise_free();
        let frame = r.render_shot(&gpu, &t, &shot).unwrap();
        let hdr = frame.hdr.as_ref().unwrap();
        let (w, h) = (frame.width as usize, frame.height as usize);
        let mut m = [0.0f64; 3];
        let lower: Vec<usize> = (h / 2 * w..h * w).collect();
        for &k in &lower {
            for (mc, rc) in m.iter_mut().zip(hdr.radiance[k]) {
                *mc += rc as f64 / lower.len() as f64;
            }
        }
        let e_over_pi = s.horizontal_illuminance_lux() / std::f64::consts::PI;
        let want = match g.texture(5) {
            Some(t) => texture_mean(&t),
            None => [0.30; 3], // the assets' concrete texture is made around 0.30
        };
        // Rendered = albedo x E / pi (the diffuse part, in the texture's colour) + a grey
        // sheen, the same in every channel.
        let sheen: Vec<f64> = (0..3).map(|c| m[c] / e_over_pi - want[c]).collect();
        eprintln!("{g:?}: rendered {m:?}, albedo {want:?}, sheen {sheen:?}");
        for c in 0..3 {
            assert!(
                (-0.01..0.06).contains(&sheen[c]) && (sheen[c] - sheen[1]).abs() < 0.01,
                "{g:?} channel {c}: rendered albedo {} against the texture's {} (sheen {sheen:?})",
                m[c] / e_over_pi,
                want[c]
            );
        }
    }
}

/// The walls' finish shows on them: black plastic walls are darker than painted ones, and
/// the floor in front of them is the same.
#[test]
fn issue_21_walls_take_their_finish() {
    let r = renderer();
    let cam = CameraModel::swarmie();
    // Facing a wall 0.6 m away: its foot fills the top of the image.
    let pose = Pose2::new_deg(1.7, 0.0, 0.0);
    let shoot = |walls: &str| {
        let s = scene(&format!(
            "[arena]\nsize_m = 4.8\n[walls]\nmaterial = \"{walls}\"\n"
        ));
        let g = r.upload_scene(&s).unwrap();
        let t = r.target(&cam).unwrap();
        let mut shot = swarmcam_renderer::Shot::still(&s, &cam, pose);
        shot.sensor = shot.sensor.noise_free();
        shot.ids = true;
        r.render_shot(&g, &t, &shot).unwrap()
    };
    let (painted, black) = (shoot("painted"), shoot("black-plastic"));
    let wall_id = painted.ids.as_ref().unwrap()[0];
    let mean_of = |f: &swarmcam_renderer::Frame, wall: bool| {
        let ids = f.ids.as_ref().unwrap();
        let px: Vec<usize> = (0..ids.len())
            .filter(|&k| (ids[k] == wall_id) == wall)
            .collect();
        assert!(px.len() > 1000, "{} pixels", px.len());
        px.iter().map(|&k| f.rgb[3 * k + 1] as f64).sum::<f64>() / px.len() as f64
    };
    assert!(mean_of(&black, true) < 0.3 * mean_of(&painted, true));
    let floor = (mean_of(&black, false), mean_of(&painted, false));
    assert!(
        (floor.0 - floor.1).abs() < 3.0,
        "the floor changed: {floor:?}"
    );
}

/// `[ground]` and `[walls]` read and write; a floor's texture is the same for the same seed;
/// an unknown material is one line naming it and the choices.
#[test]
fn issue_21_surface_keys_and_bad_values() {
    let d = temp_dir("surfaces", "cli");
    let (out, bad) = (d.join("a.png"), d.join("bad.png"));
    let file = d.join("s.toml");
    let render = |seed: u32| {
        std::fs::write(
            &file,
            format!(
                "[ground]\nmaterial = \"turf\"\nseed = {seed}\n[walls]\nmaterial = \"plywood\"\n"
            ),
        )
        .unwrap();
        let o = swarmcam()
            .args(["render", "--pose", "0,0,0", "--scene"])
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(&out).unwrap()
    };
    let (a, b, c) = (render(1), render(1), render(2));
    assert_eq!(a, b);
    assert_ne!(a, c);
    for (text, key) in [
        ("[ground]\nmaterial = \"lava\"\n", "lava"),
        ("[ground]\nseed = 3\n", "material"),
        ("[walls]\nmaterial = \"glass\"\n", "glass"),
        ("[ground]\nmaterial = \"turf\"\nshine = 1\n", "shine"),
    ] {
        std::fs::write(&file, text).unwrap();
        crate::cli::fails_cleanly(
            swarmcam()
                .args(["render", "--pose", "0,0,0", "--scene"])
                .arg(&file)
                .arg("--out")
                .arg(&bad),
            &bad,
            key,
        );
    }
    assert_eq!(GROUND_TEXELS, 512);
    assert!(GroundMaterial::Concrete.texture(0).is_none());
}

/// `[tags]`: the toner and paper a tag is printed with scale its black cells and its white,
/// as rendered (the linear radiance inside the labelled square, indoors: the 5th and 95th
/// percentiles against the default print's).
#[test]
fn issue_21_tags_take_their_print() {
    let r = renderer();
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let levels = |extra: &str| {
        let s = scene(&format!("[[cube]]\nposition_m = [0.42, -0.03]\n{extra}"));
        let g = r.upload_scene(&s).unwrap();
        let t = r.target(&cam).unwrap();
        let mut shot = swarmcam_renderer::Shot::still(&s, &cam, pose);
        shot.hdr = true;
        shot.sensor = shot.sensor.noise_free();
        let frame = r.render_shot(&g, &t, &shot).unwrap();
        let labels = swarmcam_core::labels::tag_labels(&s, &cam, &pose, &frame.range);
        let front = labels
            .iter()
            .max_by(|a, b| {
                a.visible_fraction
                    .total_cmp(&b.visible_fraction)
                    .then(b.distance_m.total_cmp(&a.distance_m))
            })
            .unwrap();
        let xs = front.corners_px.map(|c| c[0]);
        let ys = front.corners_px.map(|c| c[1]);
        let (x0, x1) = (
            xs.iter().cloned().fold(f64::MAX, f64::min),
            xs.iter().cloned().fold(0.0, f64::max),
        );
        let (y0, y1) = (
            ys.iter().cloned().fold(f64::MAX, f64::min),
            ys.iter().cloned().fold(0.0, f64::max),
        );
        let hdr = frame.hdr.unwrap();
        let mut v: Vec<f32> = Vec::new();
        for y in (y0 as usize + 2)..(y1 as usize - 1) {
            for x in (x0 as usize + 2)..(x1 as usize - 1) {
                v.push(hdr.radiance[y * frame.width as usize + x][1]);
            }
        }
        assert!(v.len() > 400, "{} pixels", v.len());
        v.sort_by(f32::total_cmp);
        (v[v.len() / 20] as f64, v[v.len() * 19 / 20] as f64)
    };
    let (dark, bright) = levels("");
    let (dark2, bright2) = levels("[tags]\nink = [0.12, 0.12]\npaper = [0.6, 0.6]\n");
    // Toner 3 times as bright (plus the same sheen); paper at 0.6 / 0.85.
    assert!(
        dark2 / dark > 2.0 && dark2 / dark < 3.2,
        "dark {dark} -> {dark2}"
    );
    assert!(
        (bright2 / bright / (0.6 / 0.85) - 1.0).abs() < 0.1,
        "bright {bright} -> {bright2}"
    );
}
