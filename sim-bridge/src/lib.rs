//! `swarmcam-sim-bridge`: connects swarmcam's camera to the rovers that carry it.
//!
//! It owns the differential-drive kinematics of a Swarmie ([`kinematics`]), the replay of
//! recorded trajectories ([`trajectory`]), the world trials and `swarmcam sim` share
//! ([`world`]: walls, cubes, bodies, sonars), and the live bridge ([`bridge`]): a JSON-lines
//! protocol over TCP or standard input and output through which an external simulator sends
//! poses and gets back camera frames, detections and each robot's tag map. It does not render:
//! the frames come from a [`bridge::Backend`] the caller supplies (the `swarmcam bridge`
//! command plugs in the renderer and the detection core).
#![deny(missing_docs)]

pub mod bridge;
pub mod kinematics;
pub mod trajectory;
pub mod trial;
pub mod world;

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A trajectory file line did not parse or broke a rule.
    #[error("{path}: line {line}: {message}")]
    Trajectory {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// A file could not be read.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What the operating system said (in the message, not chained again as a source).
        reason: std::io::Error,
    },
    /// A value out of its range (a trial's settings, a request's speed), naming its key.
    #[error(transparent)]
    Core(#[from] swarmcam_core::Error),
    /// A bridge request not of the protocol's form: the message names the key and the fix.
    #[error("{0}")]
    BadRequest(String),
    /// The backend did not answer within the request's time.
    #[error("timed out after {seconds:.1} s: the renderer is busy; try again")]
    Timeout {
        /// The request's time limit.
        seconds: f64,
    },
    /// The backend's render thread has stopped.
    #[error("the render thread has stopped")]
    BackendStopped,
    /// The backend failed to render, detect or load a scene.
    /// (The cause is in the message, not also the error's source: a chain printed whole, as
    /// `{:#}` prints it, says it once.)
    #[error("{0}")]
    Backend(BoxError),
    /// A trial rover's camera failed: the trial stops rather than take it for "saw nothing".
    #[error("rover {robot}'s camera failed: {cause}")]
    Camera {
        /// The rover, from 0.
        robot: usize,
        /// Why.
        cause: BoxError,
    },
}

/// Any error a caller's backend or camera returns.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
