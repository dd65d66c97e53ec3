//! Profile lights on the GPU: every completed web of a scene packed into two storage buffers, a
//! directory of [`ProfileEntry`] and the webs' values (read by the raster and scatter passes,
//! `shaders/profile.glsl`), and, for the `dn` method, each profile's great-circle table
//! `D_n(ψ)` (`brume_tables::great_circle`).

use crate::gpu::layout::ProfileEntry;
use crate::scene::ProfileRef;
use crate::tables::TableSource;
use brume_photometry::Profile;
use brume_tables::great_circle::{CircleLayout, CircleTable};
use std::sync::{Arc, Mutex};

/// The profile webs: a directory entry per profile, and each web's angles (radians) and
/// candela. Neither is empty (the all-features variant binds them without profiles).
pub fn pack_webs(profiles: &[ProfileRef]) -> (Vec<ProfileEntry>, Vec<f32>) {
    let mut directory = Vec::with_capacity(profiles.len().max(1));
    let mut data = Vec::new();
    for p in profiles {
        let web = &p.profile;
        let dark = web.dark_sides();
        let dark = [dark.h[0], dark.h[1], dark.v[0], dark.v[1]].iter().enumerate().map(|(k, &d)| (d as u32) << k).sum();
        directory.push(ProfileEntry {
            offset: data.len() as u32,
            nh: web.h.len() as u32,
            nv: web.v.len() as u32,
            system: web.system.id(),
            dark,
            ..Default::default()
        });
        data.extend(web.h.iter().chain(&web.v).map(|a| a.to_radians() as f32));
        data.extend(web.cd.iter().map(|&c| c as f32));
    }
    if directory.is_empty() {
        directory.push(ProfileEntry::default());
    }
    if data.is_empty() {
        data.push(0.0);
    }
    (directory, data)
}

type Baked = (Profile, CircleLayout, Arc<Vec<f32>>);
static IN_MEMORY: Mutex<Vec<Baked>> = Mutex::new(Vec::new());

/// The great-circle table of one profile (baked, or found in memory when a renderer of this
/// process already baked it). Not cached on disk: a profile bakes in about a second.
pub fn circle_table(profile: &Profile, layout: CircleLayout) -> (Arc<Vec<f32>>, TableSource) {
    if let Some((_, _, t)) = IN_MEMORY.lock().expect("table lock").iter().find(|(p, l, _)| p == profile && *l == layout) {
        return (t.clone(), TableSource::Memory);
    }
    let start = std::time::Instant::now();
    let table = CircleTable::bake(layout, &|w| profile.at_direction(w));
    let values = Arc::new(table.values.iter().map(|&v| v as f32).collect::<Vec<f32>>());
    let seconds = start.elapsed().as_secs_f64();
    tracing::info!("baked a great-circle table ({}² normals × {} angles) in {seconds:.2} s", layout.n_normal, layout.n_psi);
    IN_MEMORY.lock().expect("table lock").push((profile.clone(), layout, values.clone()));
    (values, TableSource::Baked { seconds, why: "great-circle tables are baked at start-up (about a second each)".into() })
}

/// All profiles' tables, one after the other (profile i at i · layout.len()).
pub fn circle_tables(profiles: &[ProfileRef], layout: CircleLayout) -> (Vec<f32>, Vec<(String, TableSource)>) {
    let mut all = Vec::with_capacity(layout.len() * profiles.len());
    let mut sources = Vec::new();
    for p in profiles {
        let (t, source) = circle_table(&p.profile, layout);
        all.extend_from_slice(&t);
        sources.push((p.path.display().to_string(), source));
    }
    if all.is_empty() {
        all.resize(4, 0.0);
    }
    (all, sources)
}
