/// The browser the viewer's tests use: `PRESELECT_BROWSER`, or a Chromium-family browser on
/// PATH. Included by `build.rs` (which decides whether those tests are ignored) and by
/// `tests/viewer.rs` (which runs them), so both look in the same places.
fn find_browser() -> Option<std::path::PathBuf> {
    std::env::var_os("PRESELECT_BROWSER")
        .map(std::path::PathBuf::from)
        .or_else(|| {
            let path = std::env::var_os("PATH").unwrap_or_default();
            [
                "chromium",
                "chromium-browser",
                "google-chrome",
                "google-chrome-stable",
            ]
            .iter()
            .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
            .find(|p| p.is_file())
        })
}
