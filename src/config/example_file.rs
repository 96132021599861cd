//! The shipped configuration files: the documented example is valid and is
//! the defaults; the demo's is valid.

#[test]
fn the_documented_example_is_valid_and_is_the_defaults() {
    let text = include_str!("../../config/fibregrasp.toml");
    let cfg = super::Config::from_toml_str(text, "config/fibregrasp.toml").unwrap();
    assert_eq!(
        cfg.analysis,
        crate::analysis::params::AnalysisParams::default()
    );
    assert_eq!(cfg.tracking, crate::track::TrackingParams::default());
    assert_eq!(cfg.into_raw(), super::RawConfig::default());
}

#[test]
fn the_demo_config_is_valid() {
    let text = include_str!("../../config/demo.toml");
    super::Config::from_toml_str(text, "config/demo.toml").unwrap();
}
