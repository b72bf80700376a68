//! swarmcam's integration tests: one binary, one module a concern.

mod common;

/// Bad input on the command line: one clear line, non-zero exit, no output file.
mod cli;
/// Golden images of the canonical views, judged with FLIP.
mod golden;
/// The rendered image against the core camera model and the detector.
mod render;
