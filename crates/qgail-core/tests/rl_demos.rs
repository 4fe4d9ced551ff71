//! The expert `.npz` schema: round trip, foreign (numpy-style) files, clear errors.

use qgail_core::envs::Action;
use qgail_core::rl::demos::{DemoActions, Demonstrations};
use qgail_core::rl::episodes::Episode;

fn demos() -> Demonstrations {
    let ep = |n: usize| Episode {
        observations: (0..n).map(|t| vec![0.1 * t as f64; 4]).collect(),
        actions: (0..n).map(|t| Action::Discrete(t % 2)).collect(),
        rewards: vec![1.0; n],
        terminated: false,
        qfi: vec![],
    };
    Demonstrations::from_episodes("CartPole-v1", "ppo", Some(3), &[ep(5), ep(7)])
}

#[test]
fn round_trip_keeps_everything() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let p = dir.path().join("e.npz");
    let d = demos();
    d.save(&p)?;
    let back = Demonstrations::load(&p)?;
    assert_eq!(back, d);
    assert_eq!(back.episode_lengths, vec![5, 7]);
    assert_eq!(back.mean_return(), 6.0);
    assert_eq!(back.action(1), Action::Discrete(1));
    Ok(())
}

#[test]
fn continuous_actions_and_qfi_round_trip() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let p = dir.path().join("s.npz");
    let ep = Episode {
        observations: vec![vec![0.0; 8]; 3],
        actions: vec![Action::Continuous(vec![0.5, -0.5, 1.0]); 3],
        rewards: vec![0.1, 0.2, 0.3],
        terminated: false,
        qfi: vec![0.5, 1.0, 2.0],
    };
    let d = Demonstrations::from_episodes("sensor-dephasing", "grape", None, &[ep]);
    d.save(&p)?;
    let back = Demonstrations::load(&p)?;
    assert!(matches!(
        back.actions,
        DemoActions::Continuous { dim: 3, .. }
    ));
    assert_eq!(back.qfi, Some(vec![0.5, 1.0, 2.0]));
    assert_eq!(back.seed, None);
    Ok(())
}

#[test]
fn truncated_file_gives_one_clear_line() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let p = dir.path().join("t.npz");
    demos().save(&p)?;
    let bytes = std::fs::read(&p)?;
    std::fs::write(&p, &bytes[..bytes.len() / 2])?;
    let err = Demonstrations::load(&p).unwrap_err().to_string();
    assert!(err.contains("t.npz") && err.contains("truncated"), "{err}");
    assert!(!err.contains('\n'), "{err}");
    Ok(())
}

#[test]
fn malformed_contents_name_the_array() -> anyhow::Result<()> {
    use ndarray_npy::NpzWriter;
    let dir = tempfile::tempdir()?;
    let p = dir.path().join("m.npz");
    let mut w = NpzWriter::new(std::fs::File::create(&p)?);
    w.add_array("observations", &ndarray::arr2(&[[0.0f64, 1.0]]))?;
    w.add_array("actions", &ndarray::arr1(&[0i64]))?;
    w.finish()?;
    let err = Demonstrations::load(&p).unwrap_err().to_string();
    assert!(err.contains("missing array `rewards`"), "{err}");

    // Episode lengths that do not add up.
    let mut d = demos();
    d.episode_lengths = vec![5, 6];
    let err = d.save(&dir.path().join("x.npz")).unwrap_err().to_string();
    assert!(err.contains("episode_lengths"), "{err}");

    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"hello")?;
    let err = Demonstrations::load(&junk).unwrap_err().to_string();
    assert!(
        err.contains("junk.npz") && err.contains("not a readable .npz"),
        "{err}"
    );
    Ok(())
}

#[test]
fn reads_files_written_by_numpy_from_gymnasium() -> anyhow::Result<()> {
    // crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole*.npz come from scripts/make_npz_fixture.py, which
    // printed: episode_lengths [18, 14, 12], first obs [0.013696168549358845,
    // -0.023021329194307327, -0.04590264707803726, -0.04834723472595215], actions[:5]
    // [1, 1, 1, 0, 0].
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    for (file, algo) in [
        ("rl_gymnasium_cartpole.npz", "random"),
        ("rl_gymnasium_cartpole_uncompressed.npz", "unknown"),
    ] {
        let d = Demonstrations::load(&dir.join(file))?;
        assert_eq!(d.env_id, "CartPole-v1");
        assert_eq!(d.algo, algo);
        assert_eq!(d.episode_lengths, vec![18, 14, 12]);
        assert_eq!(d.episode_returns, vec![18.0, 14.0, 12.0]);
        assert_eq!(d.observation(0)[0], 0.013696168549358845);
        let DemoActions::Discrete(a) = &d.actions else {
            panic!("discrete actions expected")
        };
        assert_eq!(&a[..5], &[1, 1, 1, 0, 0]);
    }
    Ok(())
}
