use super::*;

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn commit_replaces_the_folder_as_a_set() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("out");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("net-br-3.json"), "old").unwrap();
    std::fs::write(target.join("dataset.csv"), "old").unwrap();
    let s = Staging::begin(&target).unwrap();
    std::fs::write(s.dir().join("dataset.csv"), "new").unwrap();
    // Until the commit the old folder is untouched.
    assert_eq!(
        std::fs::read_to_string(target.join("dataset.csv")).unwrap(),
        "old"
    );
    s.commit().unwrap();
    assert_eq!(names(&target), [MANIFEST, "dataset.csv"]);
    assert_eq!(manifest::read(&target).unwrap(), ["dataset.csv"]);
    assert_eq!(
        std::fs::read_to_string(target.join("dataset.csv")).unwrap(),
        "new"
    );
    assert_eq!(names(root.path()), [".out.preselect-lock", "out"]);
}

#[test]
fn an_uncommitted_staging_folder_leaves_the_old_folder_and_nothing_else() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("out");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("a"), "old").unwrap();
    {
        let s = Staging::begin(&target).unwrap();
        std::fs::write(s.dir().join("a"), "half").unwrap();
    }
    assert_eq!(std::fs::read_to_string(target.join("a")).unwrap(), "old");
    assert_eq!(names(root.path()), [".out.preselect-lock", "out"]);
}

#[test]
fn a_second_writer_is_refused_while_the_first_holds_the_lock() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("out");
    let first = Staging::begin(&target).unwrap();
    let e = Staging::begin(&target).err().expect("locked");
    let msg = e.to_string();
    assert!(
        msg.contains("is being written by another preselect"),
        "{msg}"
    );
    assert!(
        msg.contains(&format!("pid {}", std::process::id())),
        "{msg}"
    );
    drop(first);
    assert!(Staging::begin(&target).is_ok(), "free again once dropped");
}

#[test]
fn a_merge_moves_the_files_in_and_drops_only_the_stale_ones() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("train");
    std::fs::create_dir(&target).unwrap();
    for f in ["dataset.csv", "net-br-3.json", "net-lm-1.json"] {
        std::fs::write(target.join(f), "old").unwrap();
    }
    manifest::write(&target, manifest::entries(&target).unwrap()).unwrap();
    let s = Staging::begin(&target).unwrap();
    std::fs::write(s.dir().join("net-br-1.json"), "new").unwrap();
    // A file of the user's that appears during the work is kept and not made preselect's.
    std::fs::write(target.join("notes.txt"), "mine").unwrap();
    s.commit_merge(&|n| n.starts_with("net-br-")).unwrap();
    assert_eq!(
        names(&target),
        [
            MANIFEST,
            "dataset.csv",
            "net-br-1.json",
            "net-lm-1.json",
            "notes.txt"
        ]
    );
    assert_eq!(
        manifest::read(&target).unwrap(),
        ["dataset.csv", "net-br-1.json", "net-lm-1.json"]
    );
}

#[test]
fn only_empty_or_preselect_folders_may_be_replaced() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("out");
    assert!(check_replaceable(&target).is_ok());
    std::fs::create_dir(&target).unwrap();
    assert!(check_replaceable(&target).is_ok());
    std::fs::write(target.join("thesis.tex"), "mine").unwrap();
    let e = check_replaceable(&target).unwrap_err().to_string();
    assert!(
        e.contains("did not write") && e.contains("no preselect manifest"),
        "{e}"
    );
    // A summary.json alone makes no folder preselect's.
    std::fs::write(target.join("summary.json"), "{}").unwrap();
    assert!(check_replaceable(&target).is_err());
    // A manifest that lists every entry does; one entry more and it is refused again.
    std::fs::remove_file(target.join("thesis.tex")).unwrap();
    manifest::write(&target, manifest::entries(&target).unwrap()).unwrap();
    assert!(check_replaceable(&target).is_ok());
    std::fs::write(target.join("notes.txt"), "mine").unwrap();
    let e = check_replaceable(&target).unwrap_err().to_string();
    assert!(e.contains("notes.txt"), "{e}");
    // Another tool's manifest is not preselect's.
    std::fs::remove_file(target.join("notes.txt")).unwrap();
    std::fs::write(
        target.join(MANIFEST),
        r#"{"written_by": "other", "files": ["summary.json"]}"#,
    )
    .unwrap();
    assert!(check_replaceable(&target).is_err());
}

#[test]
fn what_dead_runs_left_is_cleared_and_a_moved_folder_put_back() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("out");
    // A dead run's staging folder, and a previous folder a dead run moved aside.
    let dead = 999_999_999u32;
    std::fs::create_dir(sibling(&target, "staging", Some(dead))).unwrap();
    let old = sibling(&target, "old", Some(dead));
    std::fs::create_dir(&old).unwrap();
    std::fs::write(old.join("dataset.csv"), "previous").unwrap();
    let s = Staging::begin(&target).unwrap();
    assert_eq!(
        std::fs::read_to_string(target.join("dataset.csv")).unwrap(),
        "previous"
    );
    drop(s);
    assert_eq!(names(root.path()), [".out.preselect-lock", "out"]);
}
