//! A recorded drive for `brume capture`: CSV with a header row, columns found by name, and the
//! frame states it gives a scene (README, "Capture").

use anyhow::{bail, Result};
use brume_render::scene::{extinction_of_visibility, view_problem, Emitter, ViewProblem, MAX_COORDINATE, MIN_VISIBILITY_M};
use brume_render::{FrameState, Scene};
use brume_tables::vec3::unit;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a column sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Column {
    Time,
    Camera(usize),
    Look(usize),
    Up(usize),
    Vfov,
    Visibility,
    LightPosition(usize, usize),
    LightAim(usize, usize),
    LightScale(usize),
}

fn axis(c: &str) -> Option<usize> {
    ["x", "y", "z"].iter().position(|a| *a == c)
}

fn parse_column(name: &str) -> Option<Column> {
    Some(match name {
        "time_s" => Column::Time,
        "vfov_deg" => Column::Vfov,
        "visibility_m" => Column::Visibility,
        _ => {
            if let Some(a) = name.strip_prefix("cam_").and_then(axis) {
                Column::Camera(a)
            } else if let Some(a) = name.strip_prefix("look_").and_then(axis) {
                Column::Look(a)
            } else if let Some(a) = name.strip_prefix("up_").and_then(axis) {
                Column::Up(a)
            } else if let Some(rest) = name.strip_prefix("light") {
                let digits = rest.chars().take_while(|c| c.is_ascii_digit()).count();
                let k: usize = rest[..digits].parse().ok()?;
                match &rest[digits..] {
                    "_scale" => Column::LightScale(k),
                    tail => {
                        if let Some(a) = tail.strip_prefix("_aim_").and_then(axis) {
                            Column::LightAim(k, a)
                        } else {
                            Column::LightPosition(k, tail.strip_prefix('_').and_then(axis)?)
                        }
                    }
                }
            } else {
                return None;
            }
        }
    })
}

/// The rows of a drive: each column's value per row, and the time of each row.
pub struct Trajectory {
    path: PathBuf,
    columns: Vec<Column>,
    /// `rows[r][c]`, row r of the data (file line r + 2).
    rows: Vec<Vec<f64>>,
    /// Which column is `time_s`.
    time_column: usize,
}

/// A frame to capture: its number, time, and state.
pub struct Frame {
    pub number: usize,
    pub time_s: f64,
    pub state: FrameState,
    pub visibility_m: Option<f64>,
}

impl Trajectory {
    /// Reads and checks a drive against `scene`; errors name the file, line and column.
    pub fn load(path: &Path, scene: &Scene) -> Result<Trajectory> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))?;
        let at = |line: usize, column: &str, message: String| anyhow::anyhow!("{}:{line}, column {column}: {message}", path.display());
        let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).flexible(true).from_reader(text.as_bytes());
        let header = reader.headers().map_err(|e| anyhow::anyhow!("{}:1: {e}", path.display()))?.clone();
        if header.is_empty() || text.trim().is_empty() {
            bail!("{}: the file is empty; it needs a header row (time_s, cam_x, …) and at least one row", path.display());
        }
        let names: Vec<String> = header.iter().map(str::to_string).collect();
        let unknown: Vec<&String> = names.iter().filter(|n| parse_column(n).is_none()).collect();
        if !unknown.is_empty() {
            bail!(
                "{}:1: unknown column(s) {unknown:?}; the columns are time_s, cam_x/y/z, look_x/y/z, up_x/y/z, vfov_deg, \
                 visibility_m, light{{k}}_x/y/z, light{{k}}_aim_x/y/z, light{{k}}_scale",
                path.display()
            );
        }
        let columns: Vec<Column> = names.iter().map(|n| parse_column(n).expect("checked")).collect();
        for (i, c) in columns.iter().enumerate() {
            if columns[..i].contains(c) {
                bail!("{}:1: column {} appears twice", path.display(), names[i]);
            }
            let light = match c {
                Column::LightPosition(k, _) | Column::LightAim(k, _) | Column::LightScale(k) => Some(*k),
                _ => None,
            };
            if let Some(k) = light {
                if k >= scene.lights.len() {
                    bail!(
                        "{}:1: column {}: the scene has {} light(s), light0 to light{}",
                        path.display(),
                        names[i],
                        scene.lights.len(),
                        scene.lights.len().saturating_sub(1)
                    );
                }
                if matches!(c, Column::LightAim(..)) && scene.lights[k].emitter == Emitter::Point {
                    bail!("{}:1: column {}: light{k} is a point light, which has no aim", path.display(), names[i]);
                }
            }
        }
        let required =
            [Column::Time, Column::Camera(0), Column::Camera(1), Column::Camera(2), Column::Look(0), Column::Look(1), Column::Look(2)];
        let required_names = ["time_s", "cam_x", "cam_y", "cam_z", "look_x", "look_y", "look_z"];
        for (c, n) in required.iter().zip(required_names) {
            if !columns.contains(c) {
                bail!("{}:1: the column {n} is missing; time_s, cam_x/y/z and look_x/y/z are required", path.display());
            }
        }
        let time_column = columns.iter().position(|c| *c == Column::Time).expect("required");
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (r, record) in reader.records().enumerate() {
            let line = r + 2;
            let record = record.map_err(|e| anyhow::anyhow!("{}:{line}: {e}", path.display()))?;
            if record.len() != names.len() {
                bail!("{}:{line}: {} value(s) where the header has {} columns", path.display(), record.len(), names.len());
            }
            let mut row = Vec::with_capacity(names.len());
            for (i, cell) in record.iter().enumerate() {
                let v: f64 = cell.parse().map_err(|_| at(line, &names[i], format!("{cell:?} is not a number")))?;
                if !v.is_finite() {
                    return Err(at(line, &names[i], format!("{cell} is not finite")));
                }
                let bad = match columns[i] {
                    Column::Camera(_) | Column::Look(_) | Column::LightPosition(..) => {
                        (v.abs() > MAX_COORDINATE).then(|| format!("beyond ±{MAX_COORDINATE:e} m"))
                    }
                    Column::Vfov => (!(v > 0.0 && v < 180.0)).then(|| "must be between 0 and 180 degrees".to_string()),
                    Column::Visibility => {
                        extinction_of_visibility(v).is_none().then(|| format!("must be at least {MIN_VISIBILITY_M:.1} m"))
                    }
                    Column::LightScale(_) => (v < 0.0).then(|| "is negative; 0 turns the light off".to_string()),
                    _ => None,
                };
                if let Some(b) = bad {
                    return Err(at(line, &names[i], format!("{v} {b}")));
                }
                row.push(v);
            }
            let t = row[time_column];
            if let Some(prev) = rows.last().map(|p| p[time_column]) {
                if !(t > prev) {
                    return Err(at(line, "time_s", format!("{t} is not after the previous row's {prev}; times must increase")));
                }
            }
            rows.push(row);
        }
        if rows.is_empty() {
            bail!("{}: no data rows after the header", path.display());
        }
        Ok(Trajectory { path: path.to_path_buf(), columns, rows, time_column })
    }

    fn time(&self, r: usize) -> f64 {
        self.rows[r][self.time_column]
    }

    /// The frames: one per row, or with `fps`, at `t0 + n / fps` up to and including the last time,
    /// every column interpolated linearly between the rows around that time.
    pub fn frames(&self, scene: &Scene, fps: Option<f64>) -> Result<Vec<Frame>> {
        let n_rows = self.rows.len();
        let samples: Vec<(f64, usize, f64)> = match fps {
            None => (0..n_rows).map(|r| (self.time(r), r, 0.0)).collect(),
            Some(f) => {
                if !(f.is_finite() && f > 0.0) {
                    bail!("--fps {f}: give a positive number of frames per second");
                }
                let (t0, t1) = (self.time(0), self.time(n_rows - 1));
                let count = ((t1 - t0) * f + 1e-9).floor() as usize + 1;
                (0..count)
                    .map(|n| {
                        let t = t0 + n as f64 / f;
                        let r = (0..n_rows - 1).rev().find(|&r| self.time(r) <= t).unwrap_or(0);
                        let w = if r + 1 < n_rows { ((t - self.time(r)) / (self.time(r + 1) - self.time(r))).clamp(0.0, 1.0) } else { 0.0 };
                        (t, r, w)
                    })
                    .collect()
            }
        };
        samples.iter().enumerate().map(|(n, &(t, r, w))| self.frame_at(scene, n, t, r, w)).collect()
    }

    fn frame_at(&self, scene: &Scene, number: usize, time_s: f64, r: usize, w: f64) -> Result<Frame> {
        let line = r + 2;
        let mut values: BTreeMap<Column, f64> = BTreeMap::new();
        for (i, c) in self.columns.iter().enumerate() {
            let a = self.rows[r][i];
            let b = self.rows.get(r + 1).map(|row| row[i]).unwrap_or(a);
            values.insert(*c, if w == 0.0 { a } else { a + (b - a) * w });
        }
        let get3 = |f: &dyn Fn(usize) -> Column, default: [f64; 3]| -> [f64; 3] {
            [0, 1, 2].map(|a| values.get(&f(a)).copied().unwrap_or(default[a]))
        };
        let err = |message: String| anyhow::anyhow!("{}:{line}: frame {number} (t = {time_s} s): {message}", self.path.display());
        let mut state = FrameState::of_scene(scene);
        let cam = &mut state.camera;
        cam.position = get3(&Column::Camera, cam.position);
        cam.look_at = get3(&Column::Look, cam.look_at);
        if let Some(up) = [0, 1, 2].iter().any(|&a| values.contains_key(&Column::Up(a))).then(|| get3(&Column::Up, cam.up)) {
            cam.up = unit(up).ok_or_else(|| err("up is zero".into()))?;
        }
        if let Some(&v) = values.get(&Column::Vfov) {
            cam.vfov_deg = v;
        }
        match view_problem(cam.position, cam.look_at, cam.up) {
            Some(ViewProblem::NoDirection) => return Err(err("look_at equals the camera position".into())),
            Some(ViewProblem::UpParallel) => return Err(err("up is parallel to the view direction".into())),
            None => {}
        }
        let visibility_m = values.get(&Column::Visibility).copied();
        if let Some(v) = visibility_m {
            // Checked when the file was read (and interpolation stays between two good values).
            state.medium.extinction = [extinction_of_visibility(v).expect("a checked visibility"); 3];
        }
        for (k, light) in state.lights.iter_mut().enumerate() {
            light.position = get3(&|a| Column::LightPosition(k, a), light.position);
            if let Some(&s) = values.get(&Column::LightScale(k)) {
                light.intensity = light.intensity.map(|c| c * s);
            }
            if let Emitter::Profile { frame, .. } = &mut light.emitter {
                if [0, 1, 2].iter().any(|&a| values.contains_key(&Column::LightAim(k, a))) {
                    let aim = get3(&|a| Column::LightAim(k, a), frame.aim);
                    *frame = frame.reaimed(aim).ok_or_else(|| err(format!("light{k}'s aim is zero")))?;
                }
            }
            if brume_render::scene::too_close_to_eye(light.position, state.camera.position) {
                return Err(err(format!("light{k} is within 1 mm of the camera")));
            }
        }
        Ok(Frame { number, time_s, state, visibility_m })
    }
}
