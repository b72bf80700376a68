//! How the renderer filters a tag's cells, against the cells' exact coverage of each pixel
//! (issue 19, item 1): the camera model's rays through a grid of points across each pixel,
//! intersected with the scene's tag faces, averaged over the tag's black and white cells. It
//! knows nothing of the renderer's textures, mip levels or passes.

use glam::{DVec2, DVec3};
use swarmcam_core::frames::world_from_camera;
use swarmcam_core::scene::{TagFace, CUBE_SIZE_M, TAG_SIZE_M};
use swarmcam_core::{tag36h11, CameraModel, Pose2, Scene};
use swarmcam_renderer::{Frame, Renderer};

use crate::common::data_scene;

/// Points a side of the grid across a pixel's box.
const GRID: usize = 6;

/// The scene's tag faces, each with its cells (1.0 white).
fn faces(scene: &Scene) -> Vec<(TagFace, [f64; 100])> {
    scene
        .tag_faces()
        .into_iter()
        .map(|f| {
            let cells = tag36h11::cells(f.id).unwrap().map(|c| f64::from(c) / 255.0);
            (f, cells)
        })
        .collect()
}

/// The face a world ray from `lens` along `dir` meets first, and where on its tag (u, v in
/// units of half the black square, as [`TagFace::point`]).
fn first_face(faces: &[(TagFace, [f64; 100])], lens: DVec3, dir: DVec3) -> Option<(usize, DVec2)> {
    let half_cube = CUBE_SIZE_M / TAG_SIZE_M;
    let mut best: Option<(f64, usize, DVec2)> = None;
    for (i, (f, _)) in faces.iter().enumerate() {
        let n = f.normal();
        let facing = dir.dot(n);
        if facing >= 0.0 {
            continue;
        }
        let t = (f.center - lens).dot(n) / facing;
        if t <= 0.0 || best.is_some_and(|b| b.0 <= t) {
            continue;
        }
        let d = lens + t * dir - f.center;
        let uv = DVec2::new(d.dot(f.right), d.dot(f.down)) / (0.5 * TAG_SIZE_M);
        if uv.x.abs() <= half_cube && uv.y.abs() <= half_cube {
            best = Some((t, i, uv));
        }
    }
    best.map(|(_, i, uv)| (i, uv))
}

/// The cell's albedo at tag coordinates uv, or None off the tag's cells.
fn cell_at(cells: &[f64; 100], uv: DVec2) -> Option<f64> {
    // uv is 1 at the black square's edge, WIDTH_AT_BORDER cells from the centre over 2.
    let side = tag36h11::TOTAL_WIDTH as f64;
    let c = (uv * tag36h11::WIDTH_AT_BORDER as f64 + side) / 2.0;
    let (col, row) = (c.x.floor(), c.y.floor());
    if !(0.0..side).contains(&col) || !(0.0..side).contains(&row) {
        return None;
    }
    Some(cells[row as usize * tag36h11::TOTAL_WIDTH + col as usize])
}

/// Each pixel wholly on one tag's cells over a box `width` pixels wide around its centre: its
/// index, the face, and the cells' mean over the box.
fn coverage(
    scene: &Scene,
    cam: &CameraModel,
    pose: &Pose2,
    width: f64,
) -> Vec<(usize, usize, f64)> {
    let faces = faces(scene);
    let world_from_cam = world_from_camera(pose, &cam.mount);
    let lens = world_from_cam.translation;
    let (w, h) = (cam.resolution.width, cam.resolution.height);
    let mut out = Vec::new();
    'pixels: for i in 0..(w * h) as usize {
        let centre = DVec2::new((i % w as usize) as f64 + 0.5, (i / w as usize) as f64 + 0.5);
        let (mut face, mut sum) = (None, 0.0);
        for k in 0..GRID * GRID {
            let at = DVec2::new((k % GRID) as f64, (k / GRID) as f64);
            let px = centre + ((at + 0.5) / GRID as f64 - 0.5) * width;
            let Ok(ray) = cam.ray(px) else {
                continue 'pixels;
            };
            let dir = world_from_cam.transform_vector3(ray);
            let Some((f, uv)) = first_face(&faces, lens, dir) else {
                continue 'pixels;
            };
            if face.is_some_and(|g| g != f) {
                continue 'pixels;
            }
            face = Some(f);
            let Some(a) = cell_at(&faces[f].1, uv) else {
                continue 'pixels;
            };
            sum += a;
        }
        out.push((i, face.unwrap(), sum / (GRID * GRID) as f64));
    }
    out
}

/// The frame's linear radiance (the channels' mean) at every pixel, noise-free.
fn radiance(r: &Renderer, scene: &Scene, cam: &CameraModel, pose: &Pose2) -> Vec<f64> {
    let s = r.upload_scene(scene).unwrap();
    let t = r.target(cam).unwrap();
    let mut shot = swarmcam_renderer::Shot::still(scene, cam, *pose);
    shot.hdr = true;
    shot.sensor = shot.sensor.noise_free();
    let frame: Frame = r.render_shot(&s, &t, &shot).unwrap();
    let hdr = frame.hdr.unwrap();
    hdr.radiance
        .iter()
        .map(|p| p.iter().map(|&c| f64::from(c)).sum::<f64>() / 3.0)
        .collect()
}

/// Fits radiance = a + b * coverage on each face's pixels (its own light), and gives the RMS
/// of what the fit leaves, as a fraction of b (white less black), over all the pixels, and the
/// pixels' count.
fn residual(cov: &[(usize, usize, f64)], rad: &[f64]) -> (f64, usize) {
    let mut by_face = std::collections::BTreeMap::<usize, Vec<(f64, f64)>>::new();
    for &(i, f, c) in cov {
        by_face.entry(f).or_default().push((c, rad[i]));
    }
    let (mut sq, mut n) = (0.0, 0);
    for pts in by_face.values().filter(|p| p.len() >= 30) {
        let m = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / m, a.1 + p.1 / m));
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let b = sxy / sxx;
        let a = my - b * mx;
        sq += pts
            .iter()
            .map(|p| ((p.1 - a - b * p.0) / b).powi(2))
            .sum::<f64>();
        n += pts.len();
    }
    ((sq / n as f64).sqrt(), n)
}

/// Both shading paths' tag faces against the cells' exact coverage, on the label tests' indoor
/// view of five cubes through the monochrome webcam. The scene pass (forward) fits a box of
/// 1.25 pixels best: RMS 0.031 of white less black (0.040 at 1 and 1.5 pixels, 0.072 at 2; a
/// quarter-pixel shift of the boxes doubles it). Deferred shading, which box-filters the cells
/// over 1.25 pixels (exactly at any box size, from each tag's black sums), fits it to 0.032
/// (0.030 against 1 pixel with its box at 1 pixel: it does what it says). When its boxes wider
/// than a cell fell to the trilinear filter, it fitted 0.072 at best (BENCHMARKS.md, "Shading
/// once per output pixel"). The bounds are those with a margin, so that neither gets worse
/// unnoticed.
#[test]
fn issue_19_tag_cells_against_their_exact_coverage() {
    let scene = data_scene("cube_cluster.toml");
    let cam = CameraModel::swarmie_rgb();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let paths = [
        ("forward", crate::common::renderer(), 1.25, 0.04),
        ("deferred", crate::common::deferred_renderer(), 1.25, 0.04),
    ];
    for (name, r, width, bound) in paths {
        let rad = radiance(r, &scene, &cam, &pose);
        let cov = coverage(&scene, &cam, &pose, width);
        let (rms, n) = residual(&cov, &rad);
        eprintln!("{name}: RMS {rms:.4} of white less black from a box of {width} px, {n} pixels");
        assert!(n > 8000, "{name}: only {n} pixels wholly on a tag");
        assert!(rms < bound, "{name}: RMS {rms:.4} (max {bound})");
    }
}
