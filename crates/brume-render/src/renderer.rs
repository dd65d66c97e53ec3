//! The renderer: an engine built once from a scene (device, pipelines, tables: `engine.rs`) and
//! a ring of frame slots (`frames.rs`) synchronised by one timeline semaphore. A frame is
//!
//! 1. the raster subpass (fogged surface colour, depth),
//! 2. the compute scatter pass (distance from depth, airlight of every light added), unless
//!    the scene's [`Variant`] leaves it out (no scattering medium, or no lights),
//! 3. the copy of the requested layers to host memory.
//!
//! [`Renderer::submit`] writes a frame's camera and lights into a free slot, submits its
//! recorded command buffer and returns at once; [`Renderer::read`] waits for that frame and
//! takes its images. With N slots, frame n + 1 is recorded and submitted while frame n runs.
//! [`Renderer::render`] is the two in one call.

use crate::camera::{CameraBasis, NEAR};
use crate::engine::{Engine, Pass, RendererOptions};
use crate::error::{Error, Result};
use crate::frame::{FrameImages, PassTimes};
use crate::frames::{FrameSlot, Pending, Readout, TS_END, TS_RASTER, TS_SCATTER, TS_START};
use crate::gpu::frame_data;
use crate::gpu::layout::GpuLight;
use crate::scene::{too_close_to_eye, CameraDesc, Light, Medium, Scene, MIN_LIGHT_DISTANCE};
use crate::shared_frame::{HostMemory, SharedFrame};
use crate::tables::TableSource;
use crate::variant::Variant;
use brume_tables::vec3::norm;
use brume_vk::query::TimestampPool;
use brume_vk::sync::TimelineSemaphore;
use brume_vk::{vk, CommandBuffer, Context};

/// The value `scatter.comp` and `walk.comp` store in a pixel whose loops were cut short
/// (`pixel.glsl`, `loop_budget_left`).
pub const LOOP_BUDGET_MARK: f32 = f32::NEG_INFINITY;

/// What changes from frame to frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameState {
    pub camera: CameraDesc,
    pub lights: Vec<Light>,
    /// The medium of this frame: its extinction and albedo may change from frame to frame
    /// (fog thickening); its phase function, and whether it is grey, may not.
    pub medium: Medium,
}

impl FrameState {
    pub fn of_scene(scene: &Scene) -> FrameState {
        FrameState { camera: scene.camera.clone(), lights: scene.lights.clone(), medium: scene.medium.clone() }
    }
}

/// The host's part of a compositor frame (`docs/compositor.md`), row-major, row 0 at the top.
#[derive(Clone, Copy, Debug)]
pub struct HostFrame<'a> {
    /// Radiance leaving each surface towards the eye (linear, cd/m²; A ignored): the host's own
    /// lighting, before any attenuation between the surface and the eye.
    pub surface: &'a [[f32; 4]],
    /// Distance along each pixel's ray from the eye, metres; +inf for sky.
    pub distance: &'a [f32],
}

impl HostFrame<'_> {
    /// Every pixel present, finite radiance ≥ 0 and distance ≥ 0 (or +inf); the error names
    /// the first bad pixel.
    pub fn check(&self, width: u32, height: u32) -> Result<()> {
        let n = width as usize * height as usize;
        let at = |k: usize| format!("pixel ({}, {})", k % width as usize, k / width as usize);
        if self.surface.len() != n || self.distance.len() != n {
            return Err(Error::Other(format!(
                "the host frame has {} surface and {} distance pixels; the renderer's image is {width}×{height} = {n}",
                self.surface.len(),
                self.distance.len()
            )));
        }
        if let Some(k) = self.surface.iter().position(|p| p[..3].iter().any(|c| !(c.is_finite() && *c >= 0.0))) {
            return Err(Error::Other(format!(
                "the host's surface radiance at {} is {:?}: R, G, B must be finite and ≥ 0",
                at(k),
                &self.surface[k][..3]
            )));
        }
        if let Some(k) = self.distance.iter().position(|d| !(*d >= 0.0)) {
            return Err(Error::Other(format!(
                "the host's distance at {} is {}: it must be ≥ 0 metres (+inf for sky)",
                at(k),
                self.distance[k]
            )));
        }
        Ok(())
    }
}

/// A submitted frame, to be read with [`Renderer::read`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct FrameTicket(pub u64);

/// How many times the floor pass's command buffer dispatches it. lavapipe's timestamps around
/// one lone dispatch read 0.04–0.5 ms at times for a pass that takes 10–25 ms, and the host's
/// clock around one submission adds the submission's own cost; around eight dispatches in one
/// submission both read the pass's time, divided by eight (docs/culling.md, "The floor pass,
/// timed in bulk").
pub const FLOOR_REPEATS: u32 = 8;

/// The floor pass (`brume bench`): reads depth and writes colour, on slot 0's images.
struct Floor {
    cb: CommandBuffer,
    timestamps: TimestampPool,
}

pub struct Renderer {
    engine: Engine,
    /// The method's builder of per-frame tables, if it has them.
    frame_tables: Option<Box<dyn crate::methods::FrameTables>>,
    slots: Vec<FrameSlot>,
    timeline: TimelineSemaphore,
    /// The last value submitted on the timeline.
    timeline_value: u64,
    next_frame: u64,
    floor: Option<Floor>,
    /// The host's memory imported for zero-copy compositor frames.
    shared: Vec<SharedFrame>,
    /// The last frame's tile lists (culling) and the state they were built for: a frame of the
    /// same camera, lights and medium reuses them (and the slot that holds them skips the write).
    cull_lists: Option<CullLists>,
    /// The walks each slot's walk list should hold (walk pass): 0 (the first length), or after a
    /// frame that asked for more, a quarter more than it asked for and at least twice its room
    /// (`finish`); a slot grows to it when it is next submitted.
    walk_room: u64,
    /// The walks the last frame read asked for and the room its slot's list had, where it asked
    /// for more.
    walks_overflowed: Option<(u64, u64)>,
}

/// One frame's tile lists as the renderer keeps them: the state they were built for, their
/// bytes (shared with the slots that hold them), and `cull::TileLists`' `listed` and `needed`.
struct CullLists {
    state: FrameState,
    /// The lights they leave out: those read from pixel records (`FrameTables::read_from_records`).
    outside: Vec<bool>,
    bytes: std::sync::Arc<Vec<u8>>,
    listed: Vec<u32>,
    needed: Vec<bool>,
}

/// Host memory imported with [`Renderer::import_host_memory`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SharedId(pub usize);

impl Renderer {
    pub fn new(scene: &Scene, options: &RendererOptions) -> Result<Renderer> {
        if !(1..=4).contains(&options.frames_in_flight) {
            return Err(Error::Other(format!("frames_in_flight = {} must be 1 to 4", options.frames_in_flight)));
        }
        let (engine, frame_tables) = Engine::new(scene, options)?;
        let mut slots = Vec::with_capacity(options.frames_in_flight);
        for _ in 0..options.frames_in_flight {
            slots.push(FrameSlot::new(&engine, engine.light_capacity)?);
        }
        let timeline = TimelineSemaphore::new(&engine.ctx)?;
        // The floor pass reads slot 0's depth_image (in compositor mode, the distance image); its
        // command buffer is recorded when it is timed (Renderer::record_floor).
        let floor = match (&engine.scatter, &slots[0].scatter) {
            (Some(_), Some(_)) => {
                Some(Floor { cb: engine.ctx.allocate_command_buffer()?, timestamps: TimestampPool::new(&engine.ctx, 2)? })
            }
            _ => None,
        };
        Ok(Renderer {
            engine,
            frame_tables,
            slots,
            timeline,
            timeline_value: 0,
            next_frame: 0,
            floor,
            shared: Vec::new(),
            cull_lists: None,
            walk_room: 0,
            walks_overflowed: None,
        })
    }

    pub fn context(&self) -> &Context {
        &self.engine.ctx
    }

    pub fn variant(&self) -> &Variant {
        &self.engine.variant
    }

    /// The passes a frame records, in order.
    pub fn passes(&self) -> Vec<Pass> {
        self.engine.passes()
    }

    pub fn has_scatter_pass(&self) -> bool {
        self.engine.scatter.is_some()
    }

    /// Bytes of SPIR-V in the scatter pipeline (0 without one).
    pub fn scatter_spirv_bytes(&self) -> usize {
        self.engine.scatter_spirv_bytes()
    }

    /// Bytes of the first frame slot's walk list on the device (0 without a walk pass), and
    /// the walks it holds.
    pub fn walk_list_bytes(&self) -> (u64, u64) {
        match self.slots.first().and_then(|s| s.walk_list()) {
            Some(w) => (w.bytes(), w.capacity()),
            None => (0, 0),
        }
    }

    /// Bytes of the method's tables on the device (built once).
    pub fn table_bytes(&self) -> usize {
        self.engine.table_bytes
    }

    /// Waits for the pixel records being built in the background (`RendererOptions::pixel_records`),
    /// so that the next frame reads their lamps from them; a frame does not wait for them.
    pub fn wait_for_pixel_records(&mut self) {
        if let Some(t) = &mut self.frame_tables {
            t.wait_for_background_builds();
        }
    }

    /// Whether it keeps pixel records of profile lamps fixed to the camera
    /// (`RendererOptions::pixel_records`, where the method and scene have them).
    pub fn keeps_pixel_records(&self) -> bool {
        self.engine.scatter.as_ref().is_some_and(|s| s.scatter_records.is_some())
    }

    /// What the method's last per-frame table build made (profile lights' slice tables).
    pub fn frame_table_stats(&self) -> Option<crate::methods::FrameTableStats> {
        self.frame_tables.as_ref().map(|t| t.stats())
    }

    /// The lights listed per tile by the last submitted frame's culling (none without it).
    pub fn cull_listed(&self) -> &[u32] {
        self.cull_lists.as_ref().map(|c| c.listed.as_slice()).unwrap_or_default()
    }

    /// Per light, whether the last submitted frame's culling listed it for any tile (none
    /// without culling): a light that no tile lists is culled from the whole frame.
    pub fn cull_needed(&self) -> &[bool] {
        self.cull_lists.as_ref().map(|c| c.needed.as_slice()).unwrap_or_default()
    }

    /// Each table the method uses and where it came from.
    pub fn table_sources(&self) -> &[(String, TableSource)] {
        &self.engine.table_sources
    }

    pub fn frames_in_flight(&self) -> usize {
        self.slots.len()
    }

    /// The most lights a frame may have (fixed when the renderer is built).
    pub fn light_capacity(&self) -> usize {
        self.engine.light_capacity
    }

    fn check_state(&self, state: &FrameState) -> Result<()> {
        let e = &self.engine;
        let capacity = e.light_capacity;
        if state.lights.len() > capacity {
            return Err(Error::Other(format!(
                "a frame has {} lights, more than the renderer's light capacity of {capacity}; build the renderer with a larger \
                 capacity (RendererOptions::light_capacity, or BrumeOpenOptions::light_capacity in C; at most {})",
                state.lights.len(),
                crate::engine::MAX_LIGHT_CAPACITY
            )));
        }
        for (i, light) in state.lights.iter().enumerate() {
            check_light(i, light, e)?;
        }
        let (built, m) = (&self.engine.medium, &state.medium);
        if m.phase != built.phase {
            return Err(Error::Other("a frame's medium has another phase function than the renderer was built for".into()));
        }
        let eye = state.camera.position;
        if let Some(i) = state.lights.iter().position(|l| too_close_to_eye(l.position, eye)) {
            return Err(Error::Other(format!(
                "light[{i}] of the frame is within {MIN_LIGHT_DISTANCE} m of the camera: every view ray would pass through it \
                 and its airlight would be infinite; move the light away from the eye"
            )));
        }
        let grey = |e: [f64; 3]| e[0] == e[1] && e[1] == e[2];
        if self.engine.variant.grey && !grey(m.extinction) {
            return Err(Error::Other("a frame's extinction differs between channels, but the renderer was built for a grey medium".into()));
        }
        let fog = |m: &Medium| m.scattering().iter().any(|&s| s > 0.0);
        if !self.engine.scatter.is_some() && fog(m) {
            return Err(Error::Other(
                "a frame has a scattering medium, but the renderer was built for clear air (no scatter pass); give the scene \
                 some fog to start from"
                    .into(),
            ));
        }
        if m.extinction.iter().chain(&m.albedo).any(|v| !v.is_finite() || *v < 0.0)
            || m.extinction.iter().any(|&e| e > crate::scene::MAX_EXTINCTION)
            || m.albedo.iter().any(|&a| a > 1.0)
        {
            return Err(Error::Other(format!(
                "a frame's medium is out of range: extinction {:?} must be 0 to {} per metre, albedo {:?} 0 to 1",
                m.extinction,
                crate::scene::MAX_EXTINCTION,
                m.albedo
            )));
        }
        Ok(())
    }

    /// Writes `state` into the next slot and submits its frame (brume's own raster pass);
    /// returns at once. Fails when that slot still holds a frame that was never read (read
    /// frames in order, at most `frames_in_flight` ahead), and in compositor mode.
    pub fn submit(&mut self, state: &FrameState) -> Result<FrameTicket> {
        if self.engine.variant.compositor {
            return Err(Error::Other("this renderer is in compositor mode: submit the host's frame with submit_composite".into()));
        }
        self.submit_frame(state, None, None)
    }

    /// Compositor mode: submits a frame that attenuates the host's surfaces and adds the
    /// airlight of every light at the host's distances; returns at once.
    pub fn submit_composite(&mut self, state: &FrameState, host: &HostFrame) -> Result<FrameTicket> {
        if !self.engine.variant.compositor {
            return Err(Error::Other(
                "this renderer draws its own surfaces: build it with RendererOptions::compositor to composite onto the host's".into(),
            ));
        }
        host.check(self.engine.extent.width, self.engine.extent.height)?;
        self.submit_frame(state, Some(host), None)
    }

    /// Compositor mode, zero-copy: imports the host's memory (shared from its own Vulkan device
    /// as file descriptors, which brume owns from this call on) for frames submitted with
    /// [`Renderer::submit_composite_shared`].
    pub fn import_host_memory(&mut self, memory: &HostMemory) -> Result<SharedId> {
        let e = &self.engine;
        if !e.variant.compositor {
            memory.close();
            return Err(Error::Other("host memory is for compositor frames: build the renderer with RendererOptions::compositor".into()));
        }
        self.shared.push(SharedFrame::import(&e.ctx, e.extent.width, e.extent.height, memory)?);
        Ok(SharedId(self.shared.len() - 1))
    }

    /// Submits a compositor frame on the host's shared memory and returns at once. The host
    /// has finished writing the surface and distances (its own queue's work waited for), and
    /// leaves the three buffers alone until [`Renderer::wait`] returns; then the output holds
    /// the frame. The host's values are not checked (that would read them): a NaN gives a NaN.
    pub fn submit_composite_shared(&mut self, state: &FrameState, id: SharedId) -> Result<FrameTicket> {
        if id.0 >= self.shared.len() {
            return Err(Error::Other(format!("no host memory {} was imported ({} were)", id.0, self.shared.len())));
        }
        self.submit_frame(state, None, Some(id.0))
    }

    fn submit_frame(&mut self, state: &FrameState, host: Option<&HostFrame>, shared: Option<usize>) -> Result<FrameTicket> {
        self.check_state(state)?;
        let frame = self.next_frame;
        let n = self.slots.len();
        let slot = &mut self.slots[(frame % n as u64) as usize];
        if let Some(p) = &slot.pending {
            return Err(Error::Other(format!(
                "frame {} has not been read and its slot is needed for frame {frame}: read frames before submitting more than \
                 {n} ahead",
                p.frame
            )));
        }
        let e = &self.engine;
        let camera = CameraBasis::new(&state.camera, e.extent.width, e.extent.height);
        let inputs = |needed| crate::methods::FrameInputs {
            camera: &camera,
            lights: &state.lights,
            profiles: &e.profiles,
            medium: &state.medium,
            needed,
        };
        // The lamps read from pixel records, which the scatter pass evaluates outside the tile
        // lists; then the tile lists: a profile lamp that no list holds needs no slice tables.
        let mut outside = self.frame_tables.as_mut().map(|t| t.read_from_records(&inputs(None))).unwrap_or_default();
        outside.resize(state.lights.len(), false);
        let mut cull_ns = 0.0;
        if let Some(settings) = &e.variant.cull {
            let start = std::time::Instant::now();
            if !self.cull_lists.as_ref().is_some_and(|c| &c.state == state && c.outside == outside) {
                // The host's distances may be anything from 0; a raster pass's are at least the near plane's.
                let nearest = if e.variant.compositor { 0.0 } else { crate::camera::NEAR * (1.0 - 1e-6) };
                let lists = crate::cull::build(&camera, &state.lights, &outside, &e.profiles, &state.medium, settings, nearest);
                let bytes = std::sync::Arc::new(bytemuck::cast_slice::<u32, u8>(&lists.words).to_vec());
                let (listed, needed) = (lists.listed, lists.needed);
                self.cull_lists = Some(CullLists { state: state.clone(), outside, bytes, listed, needed });
            }
            let lists = self.cull_lists.as_ref().expect("built above");
            let bytes = lists.bytes.clone();
            slot.write_frame_tables(e, &[crate::methods::FrameBuffer { name: crate::cull::TILE_LISTS.name, index: 0, offset: 0, bytes }])?;
            cull_ns = start.elapsed().as_secs_f64() * 1e9;
        }
        let mut tables_ns = 0.0;
        let mut records_only = false;
        if let Some(t) = &mut self.frame_tables {
            let start = std::time::Instant::now();
            let needed = e.variant.cull.and(self.cull_lists.as_ref()).map(|c| c.needed.as_slice());
            let data = t.prepare(&inputs(needed))?;
            records_only = t.records_only();
            slot.write_frame_tables(e, &data)?;
            tables_ns = start.elapsed().as_secs_f64() * 1e9;
        }
        if let (Some(host), Some(upload)) = (host, &mut slot.host) {
            upload.surface.write(host.surface)?;
            upload.distance.write(host.distance)?;
        }
        if slot.walk_list().is_some_and(|w| w.capacity() < self.walk_room) {
            slot.grow_walk_items(e, self.walk_room)?;
        }
        // A slot's command buffer copies from the upload buffers or from one shared memory.
        let batches = crate::passes::scatter::ScatterPass::batches(e.variant.cull.is_some(), state.lights.len());
        if slot.recorded_for != shared || slot.light_batches != batches || slot.records_only != records_only {
            slot.light_batches = batches;
            slot.records_only = records_only;
            slot.record(e, shared.map(|k| &self.shared[k]))?;
            slot.recorded_for = shared;
        }
        let header = frame_data::header(&camera, &state.medium, e.variant.phase_layer, state.lights.len());
        let lights: Vec<GpuLight> = state.lights.iter().map(frame_data::light).collect();
        slot.frame_data.write(std::slice::from_ref(&header))?;
        slot.frame_data.write_at(std::mem::size_of_val(&header), &lights)?;
        let value = self.timeline_value + 1;
        self.timeline.submit(&e.ctx, slot.cb.raw(), value)?;
        self.timeline_value = value;
        slot.pending = Some(Pending { frame, timeline_value: value, camera, tables_ns, cull_ns });
        self.next_frame += 1;
        Ok(FrameTicket(frame))
    }

    /// Whether a submitted frame has finished on the GPU (never blocks).
    pub fn is_ready(&self, ticket: FrameTicket) -> Result<bool> {
        let p = self.pending(ticket)?;
        Ok(self.timeline.value()? >= p.timeline_value)
    }

    fn pending(&self, ticket: FrameTicket) -> Result<Pending> {
        self.slots
            .iter()
            .filter_map(|s| s.pending)
            .find(|p| p.frame == ticket.0)
            .ok_or_else(|| Error::Other(format!("frame {} is not in flight: it was read already, or never submitted", ticket.0)))
    }

    /// Waits for a submitted frame, frees its slot and reads its timestamps; the slot's index.
    fn finish(&mut self, ticket: FrameTicket) -> Result<(usize, Pending, PassTimes)> {
        let p = self.pending(ticket)?;
        self.timeline.wait(p.timeline_value)?;
        let k = self.slots.iter().position(|s| s.pending.map(|q| q.frame) == Some(ticket.0)).expect("pending frame has a slot");
        let slot = &mut self.slots[k];
        slot.pending = None;
        let ts = slot.timestamps.read_ns()?;
        let (walk_pixels, walk_items, capacity) = match slot.walk_list() {
            Some(w) => {
                let (pixels, items) = w.counts(slot.light_batches)?;
                (pixels, items, w.capacity())
            }
            None => (0, 0, 0),
        };
        self.walks_overflowed = (walk_items as u64 > capacity).then_some((walk_items as u64, capacity));
        if self.walks_overflowed.is_some() {
            // That frame walked its remaining lights whole past the list's end (exact, slower):
            // every slot's next frame gets room for a quarter more than it asked for, and at
            // least twice the room it had. (A pixel stops asking at its first walk that does
            // not fit, so the count falls short of the need; the doubling bounds the frames a
            // list takes to grow to it: Renderer::render's retries.)
            self.walk_room = self.walk_room.max(walk_items as u64 * 5 / 4).max(2 * capacity);
        }
        let times = PassTimes {
            walk_pixels,
            walk_items,
            raster_ns: ts[TS_RASTER as usize] - ts[TS_START as usize],
            scatter_ns: ts[TS_SCATTER as usize] - ts[TS_RASTER as usize],
            tables_ns: p.tables_ns,
            cull_ns: p.cull_ns,
            gpu_start_ns: ts[TS_START as usize],
            gpu_end_ns: ts[TS_END as usize],
        };
        Ok((k, p, times))
    }

    /// Waits for a submitted frame without reading its images back (a frame on shared memory:
    /// its output is the host's). An error, as for `read`, if the scatter pass marked a pixel.
    pub fn wait(&mut self, ticket: FrameTicket) -> Result<PassTimes> {
        let (k, _, times) = self.finish(ticket)?;
        if let Some((_, buffer)) = self.slots[k].readback.iter().find(|(r, _)| *r == Readout::Final) {
            let first_channel = |px: &[u8]| f32::from_le_bytes([px[0], px[1], px[2], px[3]]);
            let marked = buffer.mapped_bytes()?.chunks_exact(16).filter(|px| first_channel(px) == LOOP_BUDGET_MARK).count();
            if marked > 0 {
                return Err(self.unfinished(marked));
            }
        }
        Ok(times)
    }

    /// Waits for a submitted frame and reads back the layers the scene asks for. An error if the
    /// scatter pass marked a pixel it could not finish (`scatter.comp`).
    pub fn read(&mut self, ticket: FrameTicket) -> Result<(FrameImages, PassTimes)> {
        let (k, p, times) = self.finish(ticket)?;
        let slot = &self.slots[k];
        let extent = self.engine.extent;
        let n = (extent.width * extent.height) as usize;
        let layers = self.engine.variant.layers;
        let mut frame = FrameImages { width: extent.width, height: extent.height, ..Default::default() };
        let rgb = |v: &[f32; 4]| [v[0], v[1], v[2]];
        for (readout, buffer) in &slot.readback {
            match readout {
                Readout::Final => {
                    let v: Vec<[f32; 4]> = buffer.read(n)?;
                    frame.radiance = v.iter().map(rgb).collect();
                    if layers.depth {
                        frame.depth = v.iter().map(|p| p[3]).collect();
                    }
                }
                Readout::Airlight => {
                    let v: Vec<[f32; 4]> = buffer.read(n)?;
                    frame.airlight = v.iter().map(rgb).collect();
                    frame.lights_evaluated = v.iter().map(|p| p[3]).collect();
                }
                Readout::Surface => {
                    let v: Vec<[f32; 4]> = buffer.read(n)?;
                    frame.surface = v.iter().map(rgb).collect();
                    frame.surface_lights_evaluated = v.iter().map(|p| p[3]).collect();
                }
                Readout::Depth => {
                    // Infinite reversed-z: view distance = NEAR / depth; 0 is the sky.
                    let z: Vec<f32> = buffer.read(n)?;
                    let w = extent.width;
                    let camera = &p.camera;
                    frame.depth =
                        z.iter()
                            .enumerate()
                            .map(|(k, &z)| {
                                if z > 0.0 {
                                    (NEAR / z as f64 * norm(camera.ray(k as u32 % w, k as u32 / w))) as f32
                                } else {
                                    f32::INFINITY
                                }
                            })
                            .collect();
                }
            }
        }
        let marked = frame.radiance.iter().filter(|p| p[0] == LOOP_BUDGET_MARK).count();
        if marked > 0 {
            return Err(self.unfinished(marked));
        }
        if self.engine.scatter.is_none() {
            // No scattering: the fogged surface is the whole image and the airlight is zero.
            frame.radiance = frame.surface.clone();
            if !layers.surface {
                frame.surface.clear();
            }
            if layers.airlight {
                frame.airlight = vec![[0.0; 3]; n];
            }
        }
        Ok((frame, times))
    }

    /// The error for a frame with `marked` unfinished pixels: `WalkListFull` where its walk
    /// list filled up (the pixels that walked their lights whole ran out of loop iterations).
    fn unfinished(&self, marked: usize) -> Error {
        match self.walks_overflowed {
            Some((asked, room)) => Error::WalkListFull { pixels: marked, asked, room },
            None => Error::Unfinished { pixels: marked },
        }
    }

    /// Renders one frame and reads it back (submit, then read). A frame whose walk list filled
    /// up walks its remaining profile lights whole, which on lavapipe can run out of loop
    /// iterations where the listed walks would not: such a frame is rendered again with the
    /// list grown (to a quarter more than it asked for and at least twice its room each time,
    /// up to 4 tries).
    pub fn render(&mut self, state: &FrameState) -> Result<(FrameImages, PassTimes)> {
        let mut tries = 1;
        loop {
            let ticket = self.submit(state)?;
            match self.read(ticket) {
                Err(Error::WalkListFull { .. }) if tries < 4 => tries += 1,
                result => return result,
            }
        }
    }

    /// Records the floor pass's command buffer on slot 0's current descriptor set, each time it
    /// is timed: a frame that grew a table buffer replaced a bound view, and a command buffer
    /// recorded before it would be invalid (the validation layer's finding).
    fn record_floor(&self, floor: &Floor) -> Result<()> {
        let (Some(pass), Some(targets)) = (&self.engine.scatter, &self.slots[0].scatter) else { return Ok(()) };
        let (d, cb, timestamps) = (self.engine.ctx.device(), &floor.cb, &floor.timestamps);
        let extent = self.engine.extent;
        unsafe { d.begin_command_buffer(cb.raw(), &vk::CommandBufferBeginInfo::default()) }?;
        timestamps.reset(d, cb.raw());
        targets.out_airlight.discard_for_compute_writes(d, cb.raw());
        timestamps.write(d, cb.raw(), vk::PipelineStageFlags::TOP_OF_PIPE, 0);
        for k in 0..FLOOR_REPEATS {
            if k > 0 {
                // Each dispatch writes the image the one before wrote.
                targets.out_airlight.between_compute_writes(d, cb.raw());
            }
            pass.dispatch(d, cb.raw(), &pass.floor, &targets.set, extent);
        }
        // As after the scatter pass (FrameSlot::record), so that both are timed alike.
        targets.out_airlight.compute_writes_to_transfer_reads(d, cb.raw());
        timestamps.write(d, cb.raw(), vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);
        unsafe { d.end_command_buffer(cb.raw()) }?;
        Ok(())
    }

    /// The floor pass's time (it reads depth and writes colour) from timestamp queries and on
    /// the host's clock around its submission and wait (nanoseconds), each the mean over the
    /// `FLOOR_REPEATS` dispatches of one submission, on slot 0's images after a frame; `None`
    /// for a variant without a scatter pass. Needs no frame in flight.
    pub fn floor_pass_times(&mut self) -> Result<Option<(f64, f64)>> {
        let Some(floor) = &self.floor else { return Ok(None) };
        if let Some(p) = self.slots.iter().find_map(|s| s.pending) {
            return Err(Error::Other(format!("read frame {} before timing the floor pass", p.frame)));
        }
        self.record_floor(floor)?;
        let start = std::time::Instant::now();
        self.engine.ctx.submit_and_wait(floor.cb.raw())?;
        let host = start.elapsed().as_secs_f64() * 1e9;
        let ts = floor.timestamps.read_ns()?;
        let repeats = FLOOR_REPEATS as f64;
        Ok(Some(((ts[1] - ts[0]) / repeats, host / repeats)))
    }
}

/// A frame's light: of a kind the renderer compiled, with a profile it loaded, finite.
fn check_light(i: usize, light: &Light, e: &Engine) -> Result<()> {
    let kind = light.kind();
    if !e.variant.has_kind(kind) {
        return Err(Error::Other(format!(
            "light[{i}] of the frame is a {kind} light, but the renderer was built from a scene without {kind} lights, so their \
             shader code was left out; give the scene a {kind} light (a frame may leave it out) or build with --no-prune"
        )));
    }
    if let crate::scene::Emitter::Profile { profile, frame } = &light.emitter {
        if *profile >= e.profiles.len() {
            return Err(Error::Other(format!(
                "light[{i}] of the frame uses profile {profile}, but the renderer loaded {} profile(s) when it was built; \
                 profiles are loaded with the scene: list every profile a frame may use there",
                e.profiles.len()
            )));
        }
        if frame.aim.iter().chain(&frame.up).any(|c| !c.is_finite()) {
            return Err(Error::Other(format!("light[{i}] of the frame has a non-finite aim or up: {:?}, {:?}", frame.aim, frame.up)));
        }
    }
    if light.position.iter().any(|c| !c.is_finite() || c.abs() > crate::scene::MAX_COORDINATE) {
        return Err(Error::Other(format!(
            "light[{i}] of the frame is at {:?}: every coordinate must be finite and within ±{:e} m",
            light.position,
            crate::scene::MAX_COORDINATE
        )));
    }
    if light.intensity.iter().any(|c| !c.is_finite() || *c < 0.0)
        || light.max_intensity(&e.profiles).iter().any(|&c| c > crate::scene::MAX_CANDELA)
    {
        return Err(Error::Other(format!(
            "light[{i}] of the frame has intensity {:?}: each channel must be finite, ≥ 0 (0 is off) and at most {:e} cd at \
             the light's peak",
            light.intensity,
            crate::scene::MAX_CANDELA
        )));
    }
    Ok(())
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // Nothing submitted may still run when the slots' images and buffers go.
        let _ = self.timeline.wait(self.timeline_value);
    }
}
