//! `set_params` refusals over real TCP on 127.0.0.1: each names the key it
//! is about and says what is wrong (the variant a choice takes, a whole
//! number where one is wanted, the range a value is outside of), and the
//! parameters in use are left as they were.

use fibregrasp::config::ServerConfig;
use serde_json::{json, Value};

use crate::helpers::{code, scenes, Service, Setup};

#[test]
fn set_params_refusals_name_the_key_and_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let svc = Service::replay(
        files,
        20.0,
        false,
        Setup::server(ServerConfig {
            allow_set_params: true,
            ..Default::default()
        }),
    );
    svc.wait_for_results(1);
    let mut c = svc.client();
    let before = c.ask(json!({"cmd": "params"}))["params"].clone();
    for (params, starts) in [
        (
            json!({"polarity": "sideways"}),
            "parameter `polarity`: unknown variant `sideways`, expected `bright` or `dark`",
        ),
        (
            json!({"threshold": 70.5}),
            "parameter `threshold`: threshold must be a whole number 1..=255",
        ),
        (
            json!({"threshold": 300}),
            "parameter `threshold`: threshold 300 is outside 1..=255",
        ),
        (
            json!({"ring_edge_rays": 36.5}),
            "parameter `ring_edge_rays`: invalid type: floating point `36.5`, expected a whole number",
        ),
        (
            json!({"lambda_um": 1e30}),
            "parameter `lambda_um`: must be within 0..=10000, got",
        ),
        (
            json!({"clearance_search_um": 1e12}),
            "parameter `clearance_search_um`: must be within (0, 20000], got",
        ),
        (
            json!({"l_max_um": 1e300}),
            "parameter `l_max_um`: must be within (0, 100000], got",
        ),
        (
            json!({"ring": "yes"}),
            "parameter `ring`: invalid type: string \"yes\", expected a boolean",
        ),
        // The key of a bad value is named even beside good ones.
        (
            json!({"threshold": 70, "d_min_um": "far"}),
            "parameter `d_min_um`: invalid type: string \"far\", expected a number",
        ),
    ] {
        let e = c.ask(json!({"cmd": "set_params", "params": params}));
        assert_eq!(code(&e), "invalid_params", "{params}: {e}");
        let message = e["error"]["message"].as_str().unwrap_or_default();
        assert!(message.starts_with(starts), "{params}: {message}");
    }
    let after: Value = c.ask(json!({"cmd": "params"}))["params"].clone();
    assert_eq!(after, before, "a refused change changes nothing");
    let ok = c.ask(json!({"cmd": "set_params", "params": {"lambda_um": 200.0}}));
    assert_eq!(ok["params"]["lambda_um"], 200.0, "{ok}");
}
