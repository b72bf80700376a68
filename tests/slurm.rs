//! The dataset's Slurm job array (`scripts/dataset.sbatch`, docs/datasets.md) on a real
//! single-node Slurm (issue 20): Debian's `slurm-wlm` and `munge`, installed by
//! `scripts/ensure-slurm`; the test starts `munged`, `slurmctld -D` and `slurmd -D` with a
//! minimal `slurm.conf` in a temporary folder and stops each by its PID.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{files, run_ok, swarmcam, temp_dir};

/// The daemons this test started, stopped (SIGTERM to the PID each wrote, then waited for) when
/// dropped, whatever the test's outcome.
struct Daemons {
    dir: PathBuf,
    /// Each daemon's process and the PID file it writes.
    running: Vec<(Child, PathBuf)>,
}

impl Daemons {
    fn start(&mut self, cmd: &mut Command, pid_file: &Path, log: &str) {
        let out = std::fs::File::create(self.dir.join(log)).unwrap();
        let child = cmd
            .stdout(out.try_clone().unwrap())
            .stderr(out)
            .spawn()
            .unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
        self.running.push((child, pid_file.to_path_buf()));
    }
}

impl Drop for Daemons {
    fn drop(&mut self) {
        for (child, pid_file) in self.running.iter_mut().rev() {
            // The PID the daemon wrote (munged runs under runuser: its own PID, not the child's).
            let pid = std::fs::read_to_string(&*pid_file)
                .ok()
                .and_then(|s| s.trim().parse::<u32>().ok())
                .unwrap_or(child.id());
            let _ = Command::new("kill").arg(pid.to_string()).status();
            let deadline = Instant::now() + Duration::from_secs(10);
            while child.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
            if child.try_wait().ok().flatten().is_none() {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn wait_for(what: &str, timeout_s: u64, mut ok: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(timeout_s);
    while !ok() {
        assert!(
            Instant::now() < deadline,
            "{what} did not happen in {timeout_s} s"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// munged (as user munge), slurmctld and slurmd for one node with this machine's CPUs, their
/// state, spool, logs and sockets under `dir`; returns them and the `slurm.conf`.
fn start_slurm(dir: &Path) -> (Daemons, PathBuf) {
    let mut d = Daemons {
        dir: dir.to_path_buf(),
        running: Vec::new(),
    };
    let munge = dir.join("munge");
    std::fs::create_dir_all(&munge).unwrap();
    run_ok(Command::new("chown").arg("munge:munge").arg(&munge));
    run_ok(Command::new("chmod").arg("755").arg(dir).arg(&munge));
    let socket = munge.join("munge.sock");
    let munged_pid = munge.join("munged.pid");
    d.start(
        Command::new("runuser")
            .args(["-u", "munge", "--", "munged", "-F"])
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--pid-file={}", munged_pid.display()))
            .arg(format!("--log-file={}", munge.join("munged.log").display()))
            .arg(format!(
                "--seed-file={}",
                munge.join("munged.seed").display()
            )),
        &munged_pid,
        "munged.out",
    );
    wait_for("munged's socket", 20, || socket.exists());
    let host = run_ok(Command::new("hostname").arg("-s"))
        .trim()
        .to_string();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let conf = dir.join("slurm.conf");
    let p = |name: &str| dir.join(name).display().to_string();
    std::fs::write(
        &conf,
        format!(
            "ClusterName=swarmcamtest\nSlurmctldHost={host}\nSlurmUser=root\nSlurmdUser=root\n\
             AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket={socket}\n\
             SlurmctldPort={ctld_port}\nSlurmdPort={d_port}\n\
             StateSaveLocation={state}\nSlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctld_pid}\nSlurmdPidFile={d_pid}\n\
             SlurmctldLogFile={ctld_log}\nSlurmdLogFile={d_log}\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nMpiDefault=none\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nSwitchType=switch/none\n\
             JobCompType=jobcomp/none\nAccountingStorageType=accounting_storage/none\n\
             JobAcctGatherType=jobacct_gather/none\nReturnToService=2\n\
             NodeName={host} CPUs={cpus} State=UNKNOWN\n\
             PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            socket = socket.display(),
            ctld_port = free_port(),
            d_port = free_port(),
            state = p("state"),
            spool = p("spool"),
            ctld_pid = p("slurmctld.pid"),
            d_pid = p("slurmd.pid"),
            ctld_log = p("slurmctld.log"),
            d_log = p("slurmd.log"),
        ),
    )
    .unwrap();
    for sub in ["state", "spool"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for (daemon, pid) in [("slurmctld", "slurmctld.pid"), ("slurmd", "slurmd.pid")] {
        d.start(
            Command::new(daemon).arg("-D").arg("-f").arg(&conf),
            &dir.join(pid),
            &format!("{daemon}.out"),
        );
    }
    wait_for("the node to be idle", 60, || {
        Command::new("sinfo")
            .args(["-h", "-o", "%T"])
            .env("SLURM_CONF", &conf)
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
    });
    (d, conf)
}

/// `sbatch --wait --array=0-3 scripts/dataset.sbatch` of an 8-frame dataset: whether the array
/// succeeded.
fn submit(conf: &Path, dir: &Path) -> bool {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/dataset.sbatch");
    let o = Command::new("sbatch")
        .args(["--wait", "--array=0-3", "--chdir"])
        .arg(dir)
        .arg(format!("--output={}/slurm-%A_%a.out", dir.display()))
        .arg(&script)
        .env("SLURM_CONF", conf)
        .env("SWARMCAM", env!("CARGO_BIN_EXE_swarmcam"))
        .env("DATASET_COUNT", "8")
        .env("DATASET_SEED", "5")
        .env("DATASET_FORMATS", "coco,yolo")
        .env("DATASET_SHARDS", dir.join("shards"))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    o.status.success()
}

/// The documented job array on real Slurm: a failing task fails the array, the re-submitted
/// array resumes (the finished shards' frames kept as they were), and the merged shards are
/// byte for byte the unsharded dataset.
#[test]
fn issue_20_slurm_job_array() {
    for tool in ["sbatch", "slurmctld", "slurmd", "munged", "runuser"] {
        assert!(
            Command::new("sh")
                .args(["-c", &format!("command -v {tool}")])
                .output()
                .is_ok_and(|o| o.status.success()),
            "{tool} is missing: run scripts/test (scripts/ensure-slurm installs Slurm and MUNGE)"
        );
    }
    let dir = temp_dir("slurm", "array");
    let (daemons, conf) = start_slurm(&dir);
    // Task 2 fails: its shard folder is a file.
    let shards = dir.join("shards");
    std::fs::create_dir_all(&shards).unwrap();
    std::fs::write(shards.join("2"), "not a folder").unwrap();
    assert!(
        !submit(&conf, &dir),
        "the array succeeded with a failing task"
    );
    let kept = shards.join("0/images/frame_000000.png");
    let before = std::fs::metadata(&kept).unwrap().modified().unwrap();
    std::fs::remove_file(shards.join("2")).unwrap();
    assert!(
        submit(&conf, &dir),
        "the re-submitted array failed: see {}",
        dir.display()
    );
    assert_eq!(
        std::fs::metadata(&kept).unwrap().modified().unwrap(),
        before,
        "the resumed task made its frames again"
    );
    drop(daemons);
    let merged = dir.join("merged");
    run_ok(
        swarmcam()
            .args(["dataset", "merge"])
            .args((0..4).map(|i| shards.join(i.to_string())))
            .arg("--out")
            .arg(&merged)
            .arg("--quiet"),
    );
    let whole = dir.join("whole");
    run_ok(swarmcam().args(["dataset", "--out"]).arg(&whole).args([
        "--count",
        "8",
        "--seed",
        "5",
        "--formats",
        "coco,yolo",
        "--quiet",
    ]));
    assert_eq!(
        files(&merged),
        files(&whole),
        "the merged array differs from one run"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
