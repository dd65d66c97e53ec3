//! Issue 15, "done when": generated scene files, OBJ/MTL and profiles go through the whole
//! `brume render` path (scene loading, the output check, the renderer on the Vulkan device, the
//! finite check, the EXR write: `brume_cli::render_gpu` is what the command calls), a few thousand
//! of them. The only outcomes allowed are a clean error (nothing written, no input touched) or
//! an image within the documented bound of the f64 CPU integrator (max relative error below
//! 1e-3 on the samples the comparison counts). A few cases also run the binary itself, for the
//! exit status.

mod common;
use brume_reference::compare;
use common::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::Path;

/// A number as TOML writes it (nan and inf included).
fn num(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

fn vec_text(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", "))
}

/// Mostly ordinary values in `lo..hi`, sometimes a hostile one.
fn value(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        80 => lo..hi,
        1 => prop::sample::select(vec![0.0, -1.0, 1e-300, 1e300, 1e39, 1e19, -1e30, f64::NAN, f64::INFINITY, 1e7, 2e7]),
    ]
}

fn vector(lo: f64, hi: f64) -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![
        80 => prop::collection::vec(value(lo, hi), 3),
        1 => prop::collection::vec(value(lo, hi), 0..6),
    ]
}

/// An IES type C or A file on a coarse grid (5° or more: the slice tables' documented bound
/// holds there; the sharp-edged spot of issue 10 is a known failure tested elsewhere), with
/// random factors and symmetry.
fn ies() -> impl Strategy<Value = String> {
    let symmetry = prop::sample::select(vec![
        vec![0.0],
        vec![0.0, 45.0, 90.0],
        vec![0.0, 90.0, 180.0],
        vec![90.0, 180.0, 270.0],
        vec![0.0, 90.0, 180.0, 270.0, 360.0],
    ]);
    (symmetry, 2usize..8, prop::collection::vec(0.0f64..5000.0, 40), value(0.5, 2.0), value(0.5, 1.5), any::<bool>()).prop_map(
        |(h, nv, cd, multiplier, ballast, type_a)| {
            let (kind, h, v): (u32, Vec<f64>, Vec<f64>) = if type_a {
                (3, vec![-30.0, -10.0, 0.0, 10.0, 30.0], (0..nv).map(|k| -20.0 + 40.0 * k as f64 / (nv - 1) as f64).collect())
            } else {
                (1, h, (0..nv).map(|k| 180.0 * k as f64 / (nv - 1) as f64).collect())
            };
            let list = |a: &[f64]| a.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" ");
            let mut s = format!(
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 {} {} {} {kind} 2 0 0 0\n{} 1 10\n{}\n{}\n",
                num(multiplier),
                v.len(),
                h.len(),
                num(ballast),
                list(&v),
                list(&h)
            );
            for i in 0..h.len() {
                // Type C poles (γ = 0°, 180°) have one value in every plane, as a direction has
                // one intensity (a web that is not single-valued there is warned about: README).
                let value =
                    |j: usize| if kind == 1 && (j == 0 || j + 1 == v.len()) { cd[j % cd.len()] } else { cd[(i * 7 + j) % cd.len()] };
                s += &list(&(0..v.len()).map(|j| value(j).round()).collect::<Vec<_>>());
                s += "\n";
            }
            s
        },
    )
}

/// An OBJ of a few triangles in front of the camera, and its MTL; sometimes with a bad line.
fn obj_and_mtl() -> impl Strategy<Value = (String, String)> {
    let vertex = (value(-15.0, 15.0), value(-3.0, 3.0), value(-60.0, -2.0));
    let kd = prop_oneof![
        12 => (0.0f64..1.0).prop_map(|g| format!("Kd {g}")),
        12 => (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0).prop_map(|(r, g, b)| format!("Kd {r} {g} {b}")),
        1 => prop::sample::select(vec!["Kd".to_string(), "Kd 2".into(), "Kd 0.1 0.2".into(), "Kd x".into(), "Kd -0.5 0 0".into()]),
    ];
    // Mostly no bad line (14 in 20).
    let bad_line = prop::sample::select(
        [None; 14]
            .into_iter()
            .chain(["f 1 2 99", "v 1 two 3", "f 1", "vn x y z", "usemtl nothing", "\u{feff}"].map(Some))
            .collect::<Vec<Option<&str>>>(),
    );
    (prop::collection::vec(vertex, 3..9), kd, bad_line, any::<bool>()).prop_map(|(vs, kd, bad, with_mtl)| {
        let mut obj = if with_mtl { "mtllib m.mtl\nusemtl paint\n".to_string() } else { String::new() };
        for (x, y, z) in &vs {
            obj += &format!("v {} {} {}\n", num(*x), num(*y), num(*z));
        }
        for k in 0..vs.len() / 3 {
            obj += &format!("f {} {} {}\n", 3 * k + 1, 3 * k + 2, 3 * k + 3);
        }
        if let Some(b) = bad {
            obj += b;
            obj += "\n";
        }
        (obj, format!("newmtl paint\n{kd}\n"))
    })
}

fn light() -> impl Strategy<Value = String> {
    let point = (vector(-20.0, 20.0), value(0.0, 20000.0))
        .prop_map(|(p, cd)| format!("[[light]]\nkind = \"point\"\nposition = {}\nintensity_cd = {}\n", vec_text(&p), num(cd)));
    let profile = (vector(-20.0, 20.0), vector(-1.0, 1.0), value(0.0, 3.0)).prop_map(|(p, aim, scale)| {
        format!(
            "[[light]]\nkind = \"profile\"\nprofile = \"p.ies\"\nposition = {}\naim = {}\nscale = {}\n",
            vec_text(&p),
            vec_text(&aim),
            num(scale)
        )
    });
    prop_oneof![3 => point, 1 => profile]
}

fn medium() -> impl Strategy<Value = String> {
    let phase = prop::sample::select(vec![
        "",
        "phase = { model = \"hg\", g = 0.7 }\n",
        "phase = { model = \"hg\", g = -0.4 }\n",
        "phase = { model = \"hg\", g = 0.999 }\n",
        "phase = { model = \"rayleigh\" }\n",
        "phase = { model = \"nishita-hazy\" }\n",
        "phase = { model = \"mie\" }\n",
    ]);
    prop_oneof![
        1 => Just(String::new()),
        6 => (value(0.0, 0.2), phase.clone(), prop::option::of(value(0.0, 1.0)))
            .prop_map(|(e, p, a)| format!("[medium]\nextinction = {}\n{p}{}", num(e), a.map(|a| format!("albedo = {}\n", num(a))).unwrap_or_default())),
        2 => (value(5.0, 500.0), phase).prop_map(|(v, p)| format!("[medium]\nvisibility_m = {}\n{p}", num(v))),
        1 => Just("[medium]\nalbedo = 0.8\n".to_string()),
        1 => Just("[medium]\nextinction = 1e-300\n".to_string()),
        1 => Just("[medium]\nextinction = 1.0\n".to_string()),
        1 => Just("[medium]\nextinction = 1.5\n".to_string()),
    ]
}

#[derive(Clone, Debug)]
struct Case {
    scene: String,
    obj: String,
    mtl: String,
    ies: String,
    /// Replace one byte of the scene text (a typo), when set.
    typo: Option<(usize, u8)>,
}

fn case() -> impl Strategy<Value = Case> {
    let size = prop_oneof![60 => 2i64..12, 1 => prop::sample::select(vec![0i64, -3, 20000, 16384])];
    let camera = (vector(-2.0, 2.0), vector(-5.0, 5.0), prop::option::of(vector(-1.0, 1.0)), value(10.0, 120.0));
    (
        size.clone(),
        size,
        camera,
        medium(),
        prop::collection::vec(light(), 0..3),
        obj_and_mtl(),
        ies(),
        any::<bool>(),
        prop::option::of((any::<usize>(), any::<u8>())),
    )
        .prop_map(|(w, h, (pos, look, up, fov), medium, lights, (obj, mtl), ies, mesh, typo)| {
            let mut scene = format!(
                "[output]\nwidth = {w}\nheight = {h}\n\n[camera]\nposition = {}\nlook_at = {}\n{}vfov_deg = {}\n\n{medium}\n",
                vec_text(&pos),
                // Look ahead, mostly: along -z from the position.
                vec_text(&look.iter().enumerate().map(|(i, x)| if i == 2 { x - 30.0 } else { *x }).collect::<Vec<_>>()),
                up.map(|u| format!("up = {}\n", vec_text(&u))).unwrap_or_default(),
                num(fov)
            );
            for l in &lights {
                scene += l;
                scene += "\n";
            }
            if mesh {
                scene += "[[mesh]]\nobj = \"m.obj\"\n";
            }
            Case { scene, obj, mtl, ies, typo: typo.filter(|(at, _)| at % 10 == 0) }
        })
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap_or_default()))
        .collect();
    v.sort();
    v
}

/// Writes the case's files; the scene text with its typo applied.
fn write_case(dir: &Path, c: &Case) -> std::path::PathBuf {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let mut scene = c.scene.clone().into_bytes();
    if let Some((at, byte)) = c.typo {
        let i = at % scene.len();
        let typos = b" =[]\n.,\"#x0e-";
        scene[i] = typos[byte as usize % typos.len()];
    }
    std::fs::write(dir.join("scene.toml"), &scene).unwrap();
    write(dir, "m.obj", &c.obj);
    write(dir, "m.mtl", &c.mtl);
    write(dir, "p.ies", &c.ies);
    dir.join("scene.toml")
}

/// What `brume render` does, in process: load, check the output, render, write, with the
/// default method (`table`: the slice tables for profile lights). Until 2026-12-20 profile
/// lights took `--method cells` here; the scenes where the slice tables then failed are
/// `tests/scenes/found/` (tests/hardening.rs).
fn render_path(scene_path: &Path, out: &Path) -> anyhow::Result<(brume_render::Scene, brume_render::FrameImages)> {
    let scene = brume_render::Scene::load(scene_path)?;
    let target = brume_render::output::check(out, &scene.inputs)?;
    let frame = brume_cli::render_gpu(&scene, &options(), false)?;
    brume_render::exr_io::write(&target, &frame)?;
    Ok((scene, frame))
}

/// A runner with a fixed seed, so that CI runs the same cases every time (`BRUME_PROPERTY_SEED`
/// picks other ones; each seed tried is in the note).
fn seeded_runner(cases: u32) -> TestRunner {
    let seed: u64 = std::env::var("BRUME_PROPERTY_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(15);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = proptest::test_runner::TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &bytes);
    TestRunner::new_with_rng(Config { cases, failure_persistence: None, ..Config::default() }, rng)
}

#[test]
fn generated_scenes_give_a_clean_error_or_an_image_within_the_bound() {
    let dir = temp_dir("property");
    let out_dir = temp_dir("property-out");
    let out = out_dir.join("out.exr");
    let cases: u32 = std::env::var("BRUME_PROPERTY_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000);
    let mut runner = seeded_runner(cases);
    let counts = std::cell::RefCell::new((0u32, 0u32, 0u32));
    let result = runner.run(&case(), |c| {
        let scene_path = write_case(&dir, &c);
        let before = files(&dir);
        let _ = std::fs::remove_file(&out);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| render_path(&scene_path, &out)));
        let outcome = match outcome {
            Ok(o) => o,
            Err(_) => return Err(TestCaseError::fail(format!("panic on:\n{}", std::fs::read_to_string(&scene_path).unwrap_or_default()))),
        };
        prop_assert_eq!(&files(&dir), &before, "an input was touched");
        let leftovers: Vec<_> = files(&out_dir).into_iter().filter(|(n, _)| n.contains(".tmp-")).collect();
        prop_assert!(leftovers.is_empty(), "temporary files left: {:?}", leftovers);
        match outcome {
            Err(e) => {
                prop_assert!(!out.exists(), "an error ({}) left an output", e);
                let message = format!("{e:#}");
                if message.contains("this is a bug") {
                    if let Ok(dump) = std::env::var("BRUME_PROPERTY_DUMP") {
                        let n = std::fs::read_dir(&dump).map(|d| d.count()).unwrap_or(0);
                        let to = std::path::Path::new(&dump).join(format!("case{n}"));
                        std::fs::create_dir_all(&to).unwrap();
                        for (name, bytes) in files(&dir) {
                            std::fs::write(to.join(name), bytes).unwrap();
                        }
                    }
                }
                prop_assert!(!message.contains("this is a bug"), "a bug, not a clean error: {}\n{}", message, c.scene);
                if std::env::var("BRUME_PROPERTY_SHOW").is_ok() {
                    println!("error: {}", message.lines().next().unwrap_or(""));
                }
                if message.contains("65535") {
                    counts.borrow_mut().2 += 1;
                } else {
                    counts.borrow_mut().1 += 1;
                }
            }
            Ok((scene, gpu)) => {
                prop_assert!(out.is_file(), "no output written");
                let cpu = brume_reference::reference::render(&scene, &brume_render::FrameState::of_scene(&scene), &|| {});
                let mut cpu = cpu;
                cpu.keep_layers(&scene.layers);
                let cmp = compare::compare(&gpu, &cpu).unwrap();
                let worst = cmp.layer("RGB").map(|l| l.max).unwrap_or(0.0);
                prop_assert!(worst < 1e-3, "GPU against the integrator: max relative error {:.3e} on:\n{}", worst, c.scene);
                counts.borrow_mut().0 += 1;
            }
        }
        Ok(())
    });
    let (images, errors, budget) = *counts.borrow();
    println!(
        "{cases} cases: {images} images within 1e-3 of the integrator, {errors} clean errors, {budget} refused for lavapipe's loop budget"
    );
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(images >= cases / 10, "too few cases rendered an image ({images}): the generator tests only the parsers");
    assert!(errors >= cases / 10, "too few cases were errors ({errors}): the generator tests only good input");
}

/// The binary itself on a few generated cases: exit 0 with an EXR, or exit 1 with nothing
/// written and no panic.
#[test]
fn the_binary_exits_0_or_1_on_generated_scenes() {
    let dir = temp_dir("property-cli");
    let out_dir = temp_dir("property-cli-out");
    let out = out_dir.join("out.exr");
    let mut runner = seeded_runner(40);
    runner
        .run(&case(), |c| {
            let scene_path = write_case(&dir, &c);
            let before = files(&dir);
            let _ = std::fs::remove_file(&out);
            let o = brume().args(["render", scene_path.to_str().unwrap(), "-o", out.to_str().unwrap()]).output().unwrap();
            let stderr = String::from_utf8_lossy(&o.stderr);
            prop_assert!(!stderr.contains("panicked"), "panic: {}", stderr);
            prop_assert_eq!(&files(&dir), &before, "an input was touched");
            match o.status.code() {
                Some(0) => prop_assert!(out.is_file()),
                Some(1) => prop_assert!(!out.exists() && stderr.contains("error:"), "{}", stderr),
                other => return Err(TestCaseError::fail(format!("exit {other:?}: {stderr}"))),
            }
            Ok(())
        })
        .unwrap();
}
