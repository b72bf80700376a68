//! What a dataset holds, at a glance: its frames by lighting and by blur (none, light, heavy:
//! [`BlurClass`]), and its labelled tags and those the detection core read, by lighting. Every
//! `dataset` run (and `dataset merge`) prints it and writes it into the manifest.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use swarmcam_core::dataset::coco;
use swarmcam_core::labels::BlurClass;
use swarmcam_core::scene::Lighting;

use super::DatasetLabels;

/// Frames in each blur class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BlurCounts {
    /// Under [`BlurClass::LIGHT_PX`] of image motion.
    pub none: u64,
    /// From [`BlurClass::LIGHT_PX`] to [`BlurClass::HEAVY_PX`].
    pub light: u64,
    /// [`BlurClass::HEAVY_PX`] and over.
    pub heavy: u64,
}

impl BlurCounts {
    fn add(&mut self, class: BlurClass) {
        match class {
            BlurClass::None => self.none += 1,
            BlurClass::Light => self.light += 1,
            BlurClass::Heavy => self.heavy += 1,
        }
    }

    fn add_all(&mut self, other: &BlurCounts) {
        self.none += other.none;
        self.light += other.light;
        self.heavy += other.heavy;
    }
}

/// One lighting preset's row (or the whole dataset's).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TableRow {
    /// Frames.
    pub frames: u64,
    /// Those frames by blur.
    pub blur: BlurCounts,
    /// Labelled tags whose black square shows inside the image (the COCO annotations).
    pub tags: u64,
    /// Of those, the ones the detection core read in their frame (`read` in their labels).
    pub read: u64,
}

impl TableRow {
    fn add_all(&mut self, other: &TableRow) {
        self.frames += other.frames;
        self.blur.add_all(&other.blur);
        self.tags += other.tags;
        self.read += other.read;
    }
}

/// The dataset's table: a row a lighting preset, in the presets' order, and the totals.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DatasetTable {
    /// Rows by lighting preset (`indoor`, `overcast`, `midday-sun`), those with frames only.
    pub by_lighting: BTreeMap<String, TableRow>,
    /// Every frame.
    pub all: TableRow,
    /// Where the blur classes start, pixels of image motion during the exposure
    /// (`shot.blur_px` in the labels): light, heavy.
    pub blur_classes_px: [f64; 2],
}

/// Adds frames one label file at a time.
#[derive(Default)]
pub(super) struct Tally {
    rows: BTreeMap<&'static str, TableRow>,
}

impl Tally {
    /// Adds a frame: `annotated` is its tags that COCO annotates (inside the image).
    pub(super) fn add(&mut self, labels: &DatasetLabels, annotated: &[coco::Annotation]) {
        let row = self
            .rows
            .entry(labels.scenario.lighting.name())
            .or_default();
        row.frames += 1;
        row.blur.add(BlurClass::of(labels.labels.shot.blur_px));
        row.tags += annotated.len() as u64;
        row.read += annotated.iter().filter(|a| a.read).count() as u64;
    }

    /// The table.
    pub(super) fn table(&self) -> DatasetTable {
        let mut all = TableRow::default();
        for r in self.rows.values() {
            all.add_all(r);
        }
        DatasetTable {
            by_lighting: self.rows.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            all,
            blur_classes_px: [BlurClass::LIGHT_PX, BlurClass::HEAVY_PX],
        }
    }
}

impl DatasetTable {
    /// The table as text: a header, a row a preset with frames, and the totals.
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "{:<12} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>6}\n",
            "lighting", "frames", "none", "light", "heavy", "tags", "read", "read%"
        );
        let line = |name: &str, r: &TableRow| {
            let pct = if r.tags == 0 {
                "-".to_string()
            } else {
                format!("{:.0}", 100.0 * r.read as f64 / r.tags as f64)
            };
            format!(
                "{name:<12} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {pct:>6}\n",
                r.frames, r.blur.none, r.blur.light, r.blur.heavy, r.tags, r.read
            )
        };
        for l in Lighting::ALL {
            if let Some(r) = self.by_lighting.get(l.name()) {
                out += &line(l.name(), r);
            }
        }
        out += &line("all", &self.all);
        out += &format!(
            "blur: none under {} px of image motion during the exposure, heavy from {} px; \
             tags: labelled inside the image; read: by the detection core in that frame",
            self.blur_classes_px[0], self.blur_classes_px[1]
        );
        out
    }
}
