//! The loader on small hand-made run folders.
use super::*;
use crate::error::Classified;
use crate::scenario::builtin;

#[test]
fn the_template_takes_the_three_files_and_nothing_closes_a_script_early() {
    for tag in [STYLE_TAG, SCRIPT_TAG, DATA_TAG] {
        assert_eq!(TEMPLATE.matches(tag).count(), 1, "{tag}");
    }
    assert!(!SCRIPT.to_lowercase().contains("</script"));
    assert!(!STYLE.to_lowercase().contains("</style"));
}

/// A small run folder: extra columns, the state, component and reference columns, a
/// seams file; and no networks.
fn folder(dir: &Path) {
    let s = builtin("obstacle").unwrap();
    let summary = serde_json::json!({"rows": 2, "scenario": s});
    std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    let mut pools = String::from(
        "tile_col,tile_row,active,landed,kept,shortfall,state,component,ref_col,ref_row,\
         repaired,new_column\n",
    );
    pools.push_str("4,5,1,10,10,,kept,2,5,5,0,x\n");
    pools.push_str("5,5,1,10,3,too few compatible samples,repaired,2,5,5,3,y\n");
    pools.push_str("0,0,0,0,0,,inactive,,,,0,z\n");
    std::fs::write(dir.join("pools.csv"), pools).unwrap();
    let mut data = crate::io::dataset_columns(7).join(",") + "\n";
    data.push_str("5,5,5.5,70.5,1,0,0,0,0,0,0,3.5\n5,5,5.7,70.1,1,0,0,0,0,0,0.1,3.0\n");
    std::fs::write(dir.join("dataset.csv"), data).unwrap();
    std::fs::write(
        dir.join("seams.csv"),
        "tile_col_a,tile_row_a,tile_col_b,tile_row_b\n4,5,5,5\n",
    )
    .unwrap();
}

#[test]
fn coverage_columns_are_read_by_name() {
    let dir = tempfile::tempdir().unwrap();
    folder(dir.path());
    let d = load(dir.path()).unwrap();
    let t = &d.tiles;
    assert_eq!((t[0].state.as_str(), t[0].component), ("kept", Some(2)));
    // Tile (4, 5) names (5, 5) as its reference: that tile's best row.
    let r0 = t[0].reference.as_ref().unwrap();
    assert_eq!(r0.beta, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(r0.source.contains("tile (5, 5)"), "{}", r0.source);
    assert_eq!(t[1].state, "repaired");
    assert_eq!(t[2].state, "inactive");
    assert!(t[2].reference.is_none());
    assert_eq!(d.seams, [[[4, 5], [5, 5]]]);
    assert!(d.pools.columns.contains(&"new_column".to_string()));
    assert!(d.nets.is_empty());
    let page = html(&d);
    assert!(page.contains("\"new_column\"") && !page.contains(SCRIPT_TAG));
}

#[test]
fn an_older_file_without_state_is_derived_from_kept_and_shortfall() {
    let s = builtin("obstacle").unwrap();
    let keep = s.smoothing.keep;
    assert_eq!(tile_state("", true, keep, "", &s), "kept");
    assert_eq!(tile_state("", true, keep - 1, "", &s), "short");
    assert_eq!(tile_state("", true, keep, "budget spent", &s), "short");
    assert_eq!(tile_state("", false, 0, "", &s), "inactive");
    assert_eq!(tile_state("Unreachable", true, 0, "", &s), "unreachable");
}

#[test]
fn a_broken_folder_names_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let e = load(&dir.path().join("nothing")).unwrap_err();
    assert!(e.to_string().contains("no such folder") && e.is_bad_input());
    folder(dir.path());
    std::fs::remove_file(dir.path().join("pools.csv")).unwrap();
    let e = load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("pools.csv"), "{e}");
    folder(dir.path());
    let pools = std::fs::read_to_string(dir.path().join("pools.csv")).unwrap();
    std::fs::write(
        dir.path().join("pools.csv"),
        pools.replace("4,5,1", "99,5,1"),
    )
    .unwrap();
    let e = load(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("pools.csv: line 2: tile (99, 5) lies outside"),
        "{e}"
    );
}
