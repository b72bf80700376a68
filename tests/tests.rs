//! swarmcam's integration tests: one binary, one module a concern.

mod common;

/// The live bridge on loopback and standard input and output, its Python client, replay
/// (issue 6).
mod bridge;
/// Bad input on the command line: one clear line, non-zero exit, no output file.
mod cli;
/// The colour webcam: its mosaic and ISP against the CPU reference, the white balance
/// (issue 21).
mod colour;
/// Datasets: determinism across jobs and shards, kill and resume, COCO through pycocotools
/// (issue 5).
mod dataset;
/// Detection and mapping on rendered frames (issue 3).
mod detect_map;
/// The detector benchmark's suite and report card (issue 42).
mod detector_bench;
/// Any detector scored against the labels: `swarmcam score`, its requirements (issue 42).
mod detectors;
/// Fiducial-grade ground truth: tag poses through OpenCV, corner visibility (issue 20).
mod fiducial;
/// What a newcomer sees first: overlays, `read`, the dataset's table and preview, the contact
/// sheet (issue 40).
mod front_door;
/// The fuzz targets' checks on every committed corpus file, crashes found included (issue 43).
mod fuzz_corpus;
/// Golden images of the canonical views, judged with FLIP.
mod golden;
/// The house (issue 16): typed choices, the sensor in the camera file, errors that never hide.
mod house;
/// Kills at seeded points of `dataset` and `dataset merge`, each resumed (issue 43).
mod kills;
/// Motion blur and sensor noise (issue 4).
mod realism;
/// The rendered image against the core camera model and the detector.
mod render;
/// Coarse sub-frames re-projected from the middle one against drawn ones (issue 19).
mod reprojection;
/// Other rovers in view: scenes, labels, COCO, the tags they hide (issue 21).
mod rovers;
/// The dataset's Slurm job array on a real single-node Slurm (issue 20).
mod slurm;
/// The arena's floors and walls (issue 21).
mod surfaces;
/// How the renderer filters a tag's cells, against their exact coverage of each pixel (issue 19).
mod tag_filter;
/// Swarm trials, the visibility model against the camera, the smear curve refitted (issues 6,
/// 22).
mod trials;
