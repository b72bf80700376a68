//! The quick start's contact sheet (`swarmcam contact-sheet`): the camera's story in one
//! picture. One pile of cubes as the Swarmie sees it indoors, under overcast sky, at midday sun
//! (washed out at the webcam's fitted 0.7 ms floor, as the report's Fig. 7 says it was), at
//! midday sun through a polariser, turning at 60 deg/s and driving at 0.3 m/s; then the three
//! rovers' start views under the default arena's sun beside the same indoors. Each panel has
//! its labels drawn on it and a caption: its light, exposure, blur and "N of M tags read" (the
//! detection core against the labels).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use swarmcam_core::scene::{rover_start_poses, Lighting};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, GpuScene, RenderTarget, Renderer, Shot, ShotSpec};

use crate::error::Result;
use crate::overlay::{self, OverlayStyle};
use crate::sheet::{self, Panel};
use crate::sweep::{labelled, MIN_LABELLED_SIDE_PX};
use crate::{files, frame};

/// The pile every story panel looks at: the default arena's third pile, from 0.8, -3.05
/// facing +y (the README's example pose).
pub const PILE_POSE: (f64, f64, f64) = (0.8, -3.05, 90.0);

/// One view of the sheet: what it shows and how it was shot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SheetPanel {
    /// Short name, also its files' stem (`indoor`, `turning-60`, `rover0-sun`, ...).
    pub name: String,
    /// The caption's first line.
    pub title: String,
    /// The panel's frame as rendered (PNG), relative to the sheet's folder.
    pub image: String,
    /// Its labels (`render --labels` JSON), relative to the sheet's folder.
    pub labels: String,
    /// The light: a preset's name, or `arena` for the default arena's own sun.
    pub lighting: String,
    /// Through a polariser.
    pub polarizer: bool,
    /// Rover pose: x, y (m), heading (deg).
    pub pose: [f64; 3],
    /// Forward speed during the exposure, m/s.
    pub speed_mps: f64,
    /// Turn rate, deg/s.
    pub turn_degps: f64,
    /// The exposure the sensor chose, ms.
    pub exposure_ms: f64,
    /// How far the image moved during it, px (`shot.blur_px`).
    pub blur_px: f64,
    /// Labelled tags whose black square shows inside the image.
    pub tags: usize,
    /// Of those, the ones the detection core read (`read` in the labels).
    pub read: usize,
    /// Of those, the ones wholly visible with both sides at least
    /// [`MIN_LABELLED_SIDE_PX`] long (what `sweep` counts as labelled): the tags a detector
    /// could be asked to read.
    pub readable_size: usize,
}

/// `contact-sheet.json`: the sheet's panels in their order (left to right, top to bottom).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SheetIndex {
    /// The sheet's PNG, relative to its folder.
    pub sheet: String,
    /// Columns of panels.
    pub columns: usize,
    /// Every panel.
    pub panels: Vec<SheetPanel>,
}

/// What a panel is before it is rendered.
struct View {
    name: String,
    title: String,
    lighting: Option<Lighting>,
    pose: Pose2,
    spec: ShotSpec,
}

/// The sheet's columns.
const COLUMNS: usize = 3;

/// The twelve views: six of the pile, the three start views in the arena's sun, then indoors.
fn views() -> Vec<View> {
    let (x, y, h) = PILE_POSE;
    let pile = Pose2::new_deg(x, y, h);
    let still = ShotSpec::default();
    let story = |name: &str, title: &str, lighting, spec: ShotSpec| View {
        name: name.into(),
        title: title.into(),
        lighting: Some(lighting),
        pose: pile,
        spec,
    };
    let mut v = vec![
        story(
            "indoor",
            "indoors, 300 lux",
            Lighting::Indoor,
            still.clone(),
        ),
        story(
            "overcast",
            "overcast sky, 10,000 lux",
            Lighting::Overcast,
            still.clone(),
        ),
        story(
            "midday-sun",
            "midday sun: washed out",
            Lighting::MiddaySun,
            still.clone(),
        ),
        story(
            "midday-sun-polarizer",
            "midday sun through a polariser",
            Lighting::MiddaySun,
            ShotSpec {
                polarizer: true,
                ..still.clone()
            },
        ),
        story(
            "turning-60",
            "indoors, turning at 60 deg/s",
            Lighting::Indoor,
            ShotSpec {
                turn_degps: 60.0,
                ..still.clone()
            },
        ),
        story(
            "driving-0.3",
            "indoors, driving at 0.3 m/s",
            Lighting::Indoor,
            ShotSpec {
                speed_mps: 0.3,
                ..still.clone()
            },
        ),
    ];
    for (light, label, lighting) in [
        ("sun", "the arena's sun", None),
        ("indoor", "indoors", Some(Lighting::Indoor)),
    ] {
        for (i, pose) in rover_start_poses(3).into_iter().enumerate() {
            v.push(View {
                name: format!("rover{i}-{light}"),
                title: format!("rover {i}'s start view, {label}"),
                lighting,
                pose,
                spec: still.clone(),
            });
        }
    }
    v
}

/// What a rendered view became: its index entry, its frame's PNG and labels, and its panel.
struct Made {
    entry: SheetPanel,
    png: Vec<u8>,
    labels_json: Vec<u8>,
    panel: Panel,
}

/// What the views render with: the renderer, the camera and its target, and the default
/// arena under each light asked for so far, uploaded once.
struct Rig {
    renderer: Renderer,
    camera: CameraModel,
    target: RenderTarget,
    scenes: Vec<(Option<Lighting>, Scene, GpuScene)>,
}

impl Rig {
    /// The default arena under `lighting` (its own light for `None`), uploaded on first use.
    fn scene(&mut self, lighting: Option<Lighting>) -> Result<usize> {
        if let Some(i) = self.scenes.iter().position(|(l, ..)| *l == lighting) {
            return Ok(i);
        }
        let mut scene = Scene::default_arena();
        if let Some(l) = lighting {
            scene.set_lighting(l);
        }
        let gpu_scene = self.renderer.upload_scene(&scene)?;
        self.scenes.push((lighting, scene, gpu_scene));
        Ok(self.scenes.len() - 1)
    }
}

/// Renders one view and draws its panel.
fn make_view(rig: &mut Rig, view: &View, dir: &str) -> Result<Made> {
    let k = rig.scene(view.lighting)?;
    let (_, scene, gpu_scene) = &rig.scenes[k];
    let (renderer, camera) = (&rig.renderer, &rig.camera);
    let shot = Shot::from_spec(scene, camera, view.pose, &view.spec)?;
    let rendered = renderer.render_shot(gpu_scene, &rig.target, &shot)?;
    let labels = frame::labels(renderer.adapter_name(), scene, camera, &shot, &rendered)?;
    let shown: Vec<_> = labels.tags.iter().filter(|t| t.shows_in_image()).collect();
    let read = shown.iter().filter(|t| t.read).count();
    let big = shown.iter().filter(|t| labelled(t)).count();
    let exposure_ms = shot.exposure.exposure_s * 1e3;
    let style = OverlayStyle {
        scale: 1,
        legend: false,
    };
    let drawn = overlay::overlay(
        rendered.width,
        rendered.height,
        &rendered.rgb,
        &labels,
        style,
    )?;
    let caption = vec![
        view.title.clone(),
        format!(
            "exposure {exposure_ms:.2} ms, blur {:.1} px",
            labels.shot.blur_px
        ),
        format!(
            "{read} of {} tags read ({big} whole and {MIN_LABELLED_SIDE_PX} px or more)",
            shown.len()
        ),
    ];
    let p = view.pose;
    let entry = SheetPanel {
        name: view.name.clone(),
        title: view.title.clone(),
        image: format!("{dir}/{}.png", view.name),
        labels: format!("{dir}/{}.json", view.name),
        lighting: view.lighting.map_or("arena".into(), |l| l.name().into()),
        polarizer: view.spec.polarizer,
        pose: [p.x_m, p.y_m, p.heading_rad.to_degrees()],
        speed_mps: view.spec.speed_mps,
        turn_degps: view.spec.turn_degps,
        exposure_ms,
        blur_px: labels.shot.blur_px,
        tags: shown.len(),
        read,
        readable_size: big,
    };
    Ok(Made {
        entry,
        png: files::encode_png(&rendered.to_image())?,
        labels_json: frame::labels_json(&labels)?,
        panel: Panel {
            image: drawn,
            caption,
        },
    })
}

/// Renders the sheet to `out` (a `.png`): beside it `out` with `.json` (the [`SheetIndex`])
/// and a folder of `out`'s stem holding each panel's frame and labels. All files or none.
pub fn contact_sheet(out: &Path, adapter: Option<&str>) -> Result<SheetIndex> {
    let gpu = Gpu::new(adapter)?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let camera = CameraModel::swarmie();
    let target = renderer.target(&camera)?;
    let mut rig = Rig {
        renderer,
        camera,
        target,
        scenes: Vec::new(),
    };
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "contact-sheet".into());
    let parent = out.parent().map(Path::to_path_buf).unwrap_or_default();
    // The panels' folder first: an unwritable place fails before twelve renders.
    let dir = parent.join(&stem);
    std::fs::create_dir_all(&dir).map_err(crate::Error::io("create", &dir))?;
    let mut files_out: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut panels = Vec::new();
    let mut entries = Vec::new();
    for view in views() {
        let made = make_view(&mut rig, &view, &stem)?;
        files_out.push((parent.join(&made.entry.image), made.png));
        files_out.push((parent.join(&made.entry.labels), made.labels_json));
        panels.push(made.panel);
        entries.push(made.entry);
    }
    let title =
        "The Swarmie's webcam: one pile in six conditions; the start views in sun and indoors";
    let legend = overlay::legend(700, 1)?;
    let img = sheet::sheet(title, &panels, COLUMNS, Some(&legend))?;
    let index = SheetIndex {
        sheet: out
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        columns: COLUMNS,
        panels: entries,
    };
    let mut json = serde_json::to_vec_pretty(&index)?;
    json.push(b'\n');
    files_out.push((out.with_extension("json"), json));
    files_out.push((out.to_path_buf(), files::encode_png(&img)?));
    files::write_all_or_nothing(&files_out)?;
    Ok(index)
}
