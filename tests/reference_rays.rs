//! The CPU integrator against six independently computed rays (40-digit mpmath integration of
//! the angular form; tests/data/reference-rays.json was computed outside brume, independently of it).

use brume_tables::reference::point_airlight;
use brume_tables::{Phase, RayLight};
use serde_json::Value;

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [0, 1, 2].map(|i| a[i].as_f64().expect("number"))
}

#[test]
fn integrator_reproduces_the_reference_rays_to_1e_9() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/reference-rays.json")).expect("reference rays");
    let doc: Value = serde_json::from_str(&text).expect("json");
    let rays = doc["rays"].as_array().expect("rays");
    assert_eq!(rays.len(), 6);
    for ray in rays {
        let name = ray["name"].as_str().unwrap();
        let distance = match &ray["distance"] {
            Value::String(s) if s == "inf" => f64::INFINITY,
            v => v.as_f64().unwrap(),
        };
        let phase = Phase::from_model(ray["phase"]["model"].as_str().unwrap(), ray["phase"]["g"].as_f64()).unwrap();
        let sigma_t = ray["extinction"].as_f64().unwrap();
        let sigma_s = sigma_t * ray["albedo"].as_f64().unwrap();
        let light = &ray["light"];
        let geo = RayLight::new(vec3(&ray["origin"]), vec3(&ray["direction"]), distance, vec3(&light["position"]));
        let got = point_airlight(&geo, sigma_t, sigma_s, light["intensity_cd"].as_f64().unwrap(), &phase);
        let want = ray["airlight"].as_f64().unwrap();
        let rel = ((got.value - want) / want).abs();
        println!("{name}: {:.15e} vs {want:.15e}, relative error {rel:.2e}", got.value);
        assert!(rel < 1e-9, "{name}: {} vs {want} (relative error {rel:e})", got.value);
    }
}
