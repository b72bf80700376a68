//! Issue 16, the house: closed sets are typed on the command line, the sensor comes with the
//! camera file, and a trial's camera failure is never taken for "saw nothing".

use std::path::PathBuf;

use crate::common::swarmcam;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("house", name)
}

/// Every closed set is a typed choice: a value outside it is refused in one line that names
/// the flag and the value and lists the choices, before anything runs.
#[test]
fn issue_16_closed_sets_are_typed_choices() {
    let cases: [(&[&str], &str, &str, &str); 6] = [
        (
            &["render", "--pose", "0,0,0", "--out", "x.png"],
            "--lighting",
            "noon",
            "midday-sun",
        ),
        (
            &["map", "--pixel", "200,160"],
            "--model",
            "linear",
            "camera",
        ),
        (
            &["sweep", "--values", "0"],
            "--param",
            "brightness",
            "sun-elevation",
        ),
        (&["trial"], "--search", "spiral", "weighted"),
        (&["trial"], "--distribution", "ring", "power-law"),
        (&["trial"], "--magnetometer", "gps", "calibrated"),
    ];
    for (cmd, flag, bad, choice) in cases {
        let o = swarmcam().args(cmd).args([flag, bad]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag} {bad}: {err}");
        assert_eq!(err.lines().count(), 1, "{flag} {bad}: {err}");
        assert!(
            err.contains(flag) && err.contains(bad) && err.contains(choice),
            "{flag} {bad}: {err}"
        );
    }
    // And each choice is taken.
    let o = swarmcam()
        .args(["map", "--pixel", "200,160", "--model", "camera", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["model"], "camera");
}

/// The gazebo camera written out and renamed still renders with the gazebo sensor: the sensor
/// is in the file (`swarmcam_sensor`), not guessed from the name.
#[test]
fn issue_16_a_renamed_gazebo_camera_keeps_its_sensor() {
    let d = temp_dir("sensor");
    let o = swarmcam()
        .args(["camera", "--print", "gazebo"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let yaml = String::from_utf8(o.stdout)
        .unwrap()
        .replace("camera_name: gazebo", "camera_name: our_sim");
    let file = d.join("our_sim.yaml");
    std::fs::write(&file, yaml).unwrap();
    let (png, labels) = (d.join("a.png"), d.join("a.json"));
    let o = swarmcam()
        .args(["render", "--pose", "0,0,0", "--camera"])
        .arg(&file)
        .arg("--out")
        .arg(&png)
        .arg("--labels")
        .arg(&labels)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&labels).unwrap()).unwrap();
    assert_eq!(v["camera"]["name"], "our_sim");
    assert_eq!(v["shot"]["sensor"], "gazebo");
}

/// A trial whose rendered camera cannot work exits non-zero with the cause, on one line.
#[test]
fn issue_16_a_trial_whose_camera_fails_says_why() {
    let o = swarmcam()
        .args([
            "trial",
            "--minutes",
            "1",
            "--camera-in-the-loop",
            "--adapter",
            "no-such-gpu",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("no-such-gpu"), "{err}");
}
