//! GPU ray casting (beyond the lecture): one compute invocation per pixel marches its ray
//! through the volume, the renderer VTK, ParaView and game engines ship
//! (Krüger and Westermann 2003; single pass since Stegmaier et al. 2005). It draws the CPU
//! reference's image, not an approximation of it: the same camera rays, the same segments
//! and sample positions, the taps weighted in the shader. Rays leap over the min–max blocks
//! the transfer function cannot show ([`crate::blocks`], rebuilt with the ray caster when the
//! TF or the volume changes), which changes no pixel. Shader: `shaders/raycast.wgsl`.

use super::{Gpu, GpuError, check_bytes};
use crate::blocks;
use crate::camera::{Camera, Projection};
use crate::classification::Lut;
use crate::gradient::Estimator;
use crate::illumination::Light;
use crate::integral::Rule;
use crate::preintegration::PreIntegrated;
use crate::reconstruction::Filter;
use crate::render::{Classification, ScalarColour};
use crate::render::{Image, RenderSettings};
use crate::tf2d::GradientClassifier;
use crate::traversal::{MAX_SEGMENTS, Mode, Order, jitter_offset};
use crate::volume::{Grid, ScalarField};
use glam::Vec3;
use std::sync::Mutex;

/// The ray-casting shader, compiled into the crate, with the Phong terms it shares with the
/// slicer (`shaders/phong.wgsl`) after it.
pub const RAYCAST_WGSL: &str = concat!(
    include_str!("../../shaders/raycast.wgsl"),
    include_str!("../../shaders/phong.wgsl")
);

/// What a replacement march loop is given ([`RayCaster::with_march`]).
pub const MARCH_INTERFACE_WGSL: &str = include_str!("../../shaders/march_interface.wgsl");

/// The ray caster's call of its own march loop, which [`RayCaster::with_march`] replaces.
const MARCH_CALL: &str = "colour = march(ray, t.x, t.y, offset, through_plane);";

/// The call of a replacement march loop: from the clipped interval's entry, along the ray.
const MARCH_RAY_CALL: &str = "colour = march_ray(clamp(ray.origin + ray.dir * t.x, \
                              vec3<f32>(0.0), params.box_max.xyz), ray.dir, t.y - t.x);";

/// The ray-casting shader with `march` (a WGSL `fn march_ray(entry: vec3<f32>, dir:
/// vec3<f32>, length: f32) -> vec3<f32>`) drawing every pixel in place of its own loop:
/// `march` first, so that naga's line numbers are its own, then the interface
/// ([`MARCH_INTERFACE_WGSL`]) and the ray caster. `None` if the ray caster's call of its loop
/// is not where this expects it.
pub fn march_shader(march: &str) -> Option<String> {
    RAYCAST_WGSL.contains(MARCH_CALL).then(|| {
        format!(
            "{march}\n{MARCH_INTERFACE_WGSL}\n{}",
            RAYCAST_WGSL.replacen(MARCH_CALL, MARCH_RAY_CALL, 1)
        )
    })
}

/// Parses and validates `source` with naga: `Err` is naga's message, its lines those of
/// `source` and its file named `path`.
pub fn validate_wgsl(source: &str, path: &str) -> Result<(), String> {
    use wgpu::naga::{front::wgsl, valid};
    let module =
        wgsl::parse_str(source).map_err(|e| e.emit_to_string_with_path(source, path))?;
    valid::Validator::new(
        valid::ValidationFlags::all(),
        valid::Capabilities::default(),
    )
    .validate(&module)
    .map(|_| ())
    .map_err(|e| e.emit_to_string_with_path(source, path))
}

/// Cells per brick edge of the volume's bricked layout (`BRICK_CELLS` in the shader), and
/// nodes (the far faces included).
const BRICK_CELLS: usize = 8;
const BRICK_NODES: usize = BRICK_CELLS + 1;

/// Bricks per axis: ⌈cells / BRICK_CELLS⌉, one cell along an axis of one node.
fn brick_counts(dims: [usize; 3]) -> [usize; 3] {
    dims.map(|n| n.saturating_sub(1).max(1).div_ceil(BRICK_CELLS))
}

/// The bricked copy's length in nodes.
fn bricked_nodes(dims: [usize; 3]) -> u64 {
    brick_counts(dims).iter().product::<usize>() as u64 * BRICK_NODES.pow(3) as u64
}

/// The compute workgroup's side: 8×8 pixels per workgroup (on lavapipe, narrower or wider
/// groups are slower).
const GROUP: u32 = 8;

/// A volume and its LUT uploaded for ray casting, with the compute pipeline that draws them.
pub struct RayCaster<'g> {
    gpu: &'g Gpu,
    grid: Grid,
    /// The field's zero-gradient guard ([`crate::gradient::zero_gradient`]).
    zero_gradient: f32,
    volume: wgpu::Buffer,
    lut: wgpu::Buffer,
    lut_len: u32,
    layout: wgpu::BindGroupLayout,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    /// Blocks of [`blocks::BLOCK`]³ cells per axis, and each one's clearance under the LUT
    /// ([`blocks::clearance`]).
    block_counts: [usize; 3],
    /// Whether the volume is bricked (`BRICKED` in the shader) or x fastest.
    bricked: bool,
    /// Each block's s-range ([`blocks::ranges`]), kept to rebuild the clearances for a new TF.
    block_ranges: Vec<(f32, f32)>,
    clearance: wgpu::Buffer,
    /// Whether rays skip the blocks the LUT cannot show (composite and absorption).
    skipping: bool,
    /// The pre-integration table ((C, α) entries, one zero entry before one is given), its
    /// side and the segment length it is for (units of Δ₀).
    table: wgpu::Buffer,
    table_side: u32,
    table_length: f32,
    /// The 2-D TF's table as a texture (one zero texel before one is given), its entries
    /// along s and g, and g₉₉.₅ (0 for none: every g is 0); `tf2d_on` while it classifies.
    tf2d: wgpu::TextureView,
    tf2d_size: (u32, u32),
    tf2d_scale: f32,
    tf2d_on: bool,
    /// The pipelines made so far, one per [`Variant`] drawn.
    pipelines: Mutex<Vec<(Variant, wgpu::ComputePipeline)>>,
}

/// What a pipeline is specialised for: the shader's override constants, fixed at creation so
/// that the driver compiles only the code a frame runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Variant {
    mode: u32,
    flags: [(&'static str, bool); 23],
}

impl Variant {
    fn of(s: &RenderSettings, skipping: bool, bricked: bool, tf2d: bool) -> Variant {
        let mode = match s.mode {
            Mode::Composite => 0,
            Mode::Absorption => 1,
            Mode::Mip => 2,
            Mode::Minip => 3,
            Mode::Average => 4,
            Mode::Additive => 5,
            Mode::Threshold { .. } => 6,
            Mode::ThresholdAccumulate { .. } => 7,
        };
        let phong = s.shading.map(|sh| sh.phong).unwrap_or_default();
        let estimator = s.gradient.estimator;
        Variant {
            mode,
            flags: [
                ("OPACITY_CORRECTION", s.opacity_correction),
                ("TRILINEAR", s.filter == Filter::Trilinear),
                ("JITTER", s.jitter.is_some()),
                ("BACK_TO_FRONT", s.order == Order::BackToFront),
                ("TF_COLOUR", s.scalar_colour == ScalarColour::Tf),
                ("RULE_LEFT", s.rule == Rule::Left),
                ("RULE_RIGHT", s.rule == Rule::Right),
                ("SHADING", s.shading.is_some()),
                ("TWO_SIDED", phong.two_sided),
                ("GUARD", s.gradient_guard),
                ("HIGHLIGHT_GUARDED", s.highlight_guarded),
                ("GRADIENT_TRILINEAR", s.gradient.filter == Filter::Trilinear),
                ("GRADIENT_OPACITY", s.gradient_opacity.is_some()),
                ("FORWARD_DIFFERENCES", estimator == Estimator::Forward),
                ("SOBEL", estimator == Estimator::Sobel),
                // A pre-integrated segment sees the s between its ends, which may leave the
                // blocks its ends lie in: no skipping.
                (
                    "SKIP",
                    skipping && s.classification != Classification::PreIntegrated,
                ),
                (
                    "PRE_CLASSIFICATION",
                    s.classification == Classification::Pre,
                ),
                ("BRICKED", bricked),
                (
                    "PREINTEGRATED",
                    s.classification == Classification::PreIntegrated,
                ),
                ("CROP", s.clip.crop.is_some()),
                ("PLANE", s.clip.plane.is_some()),
                ("CAP", s.clip.cap && s.clip.plane.is_some()),
                ("TF2D", tf2d),
            ],
        }
    }

    /// The override constants' values, as the pipeline descriptor takes them.
    fn constants(&self) -> Vec<(&'static str, f64)> {
        std::iter::once(("MODE", f64::from(self.mode)))
            .chain(
                self.flags
                    .iter()
                    .map(|&(name, on)| (name, f64::from(u8::from(on)))),
            )
            .collect()
    }
}

impl<'g> RayCaster<'g> {
    /// Uploads `field` (s, empty voxels as −1, x fastest) and `lut` as storage buffers. Sizes are checked against the device's limits before anything is
    /// allocated on it.
    pub fn new(
        gpu: &'g Gpu,
        field: &ScalarField,
        lut: &Lut,
    ) -> Result<RayCaster<'g>, GpuError> {
        gpu.checked(|| Self::upload(gpu, field, lut, RAYCAST_WGSL, true))
    }

    /// [`RayCaster::new`] with the volume x fastest, as a device too small for the bricked
    /// copy has it: the same image (a test compares the two).
    pub fn unbricked(
        gpu: &'g Gpu,
        field: &ScalarField,
        lut: &Lut,
    ) -> Result<RayCaster<'g>, GpuError> {
        gpu.checked(|| Self::upload(gpu, field, lut, RAYCAST_WGSL, false))
    }

    /// Whether the volume is held in bricks (else x fastest, where the bricked copy does not
    /// fit the device).
    pub fn is_bricked(&self) -> bool {
        self.bricked
    }

    /// A ray caster whose every pixel is drawn by `march`, a WGSL `march_ray` written against
    /// [`MARCH_INTERFACE_WGSL`] (lab 10's), in place of its own loop; no empty-space skipping.
    /// The rays, their clipping and the readback are the ray caster's. A `march` that does
    /// not compile is [`GpuError::Shader`] with naga's message, its lines those of `march`
    /// and its file named `path`.
    pub fn with_march(
        gpu: &'g Gpu,
        field: &ScalarField,
        lut: &Lut,
        march: &str,
        path: &str,
    ) -> Result<RayCaster<'g>, GpuError> {
        let source = march_shader(march).ok_or_else(|| {
            GpuError::Shader("raycast.wgsl no longer calls its march loop as expected".into())
        })?;
        validate_wgsl(&source, path).map_err(GpuError::Shader)?;
        gpu.checked(|| Self::upload(gpu, field, lut, &source, true))
            .map(RayCaster::without_skipping)
    }

    fn upload(
        gpu: &'g Gpu,
        field: &ScalarField,
        lut: &Lut,
        source: &str,
        bricks: bool,
    ) -> Result<RayCaster<'g>, GpuError> {
        let grid = *field.grid();
        let dims = grid.dims();
        let limits = gpu.device.limits();
        let voxels = (dims[0] * dims[1] * dims[2]) as u64;
        let binding = limits.max_storage_buffer_binding_size;
        let limit = binding.min(limits.max_buffer_size.min(super::MAX_ALLOCATION));
        // Bricked where the copy fits the device, else x fastest.
        let bricked = bricks && bricked_nodes(dims) * 4 <= limit;
        let bytes = if bricked { bricked_nodes(dims) } else { voxels } * 4;
        if bytes > binding {
            return Err(GpuError::TooManyBytes {
                what: "the volume buffer",
                bytes,
                limit: binding,
            });
        }
        check_bytes(gpu, "the volume buffer", bytes)?;
        let lut_bytes = lut.len() as u64 * 16;
        check_bytes(gpu, "the LUT", lut_bytes)?;
        // ANCHOR: volume_buffer
        // The volume: s, with empty voxels as −1 (a shader cannot test for NaN reliably), in
        // bricks of BRICK_CELLS³ cells with their far faces: a cell's eight corners in one
        // brick, at fixed offsets from the first.
        let s = |v: f32| if v.is_nan() { -1.0 } else { v };
        let values: Vec<f32> = if bricked {
            let nb = brick_counts(dims);
            let node = |b: usize, l: usize, n: usize| (b * BRICK_CELLS + l).min(n - 1);
            let mut out = Vec::with_capacity(bricked_nodes(dims) as usize);
            for (bz, by, bx) in (0..nb[2])
                .flat_map(|z| (0..nb[1]).flat_map(move |y| (0..nb[0]).map(move |x| (z, y, x))))
            {
                for w in 0..BRICK_NODES {
                    for v in 0..BRICK_NODES {
                        for u in 0..BRICK_NODES {
                            out.push(s(field.at(
                                node(bx, u, dims[0]),
                                node(by, v, dims[1]),
                                node(bz, w, dims[2]),
                            )));
                        }
                    }
                }
            }
            out
        } else {
            field.values().iter().map(|&v| s(v)).collect()
        };
        let volume = storage(gpu, "volume", bytemuck::cast_slice(&values));
        // ANCHOR_END: volume_buffer
        // The min–max blocks and their clearances under the LUT, for empty-space skipping.
        let (block_counts, block_ranges) = blocks::ranges(field);
        let (lut_buffer, clearance) =
            Self::classify_blocks(gpu, lut, &block_ranges, block_counts);
        // The shader and the layout of its five bindings (pipelines are made per variant).
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("raycast"),
                source: wgpu::ShaderSource::Wgsl(source.to_owned().into()),
            });
        let entry = |binding: u32, ty: wgpu::BindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty,
            count: None,
        };
        let buffer = |ty: wgpu::BufferBindingType| wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let read_only = wgpu::BufferBindingType::Storage { read_only: true };
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("raycast"),
                entries: &[
                    entry(0, buffer(wgpu::BufferBindingType::Uniform)),
                    entry(1, buffer(read_only)),
                    entry(2, buffer(read_only)),
                    entry(3, buffer(read_only)),
                    entry(
                        4,
                        buffer(wgpu::BufferBindingType::Storage { read_only: false }),
                    ),
                    entry(5, buffer(read_only)),
                    entry(6, buffer(read_only)),
                    entry(
                        7,
                        wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                    ),
                ],
            });
        let pipeline_layout =
            gpu.device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("raycast"),
                    bind_group_layouts: &[Some(&layout)],
                    immediate_size: 0,
                });
        Ok(RayCaster {
            gpu,
            grid,
            zero_gradient: crate::gradient::zero_gradient(field),
            volume,
            lut: lut_buffer,
            lut_len: lut.len() as u32,
            layout,
            module,
            pipeline_layout,
            bricked,
            block_counts,
            block_ranges,
            clearance,
            skipping: true,
            table: storage(gpu, "table", bytemuck::cast_slice(&[0.0f32; 4])),
            table_side: 0,
            table_length: 0.0,
            tf2d: tf2d_texture(gpu, (1, 1), &[0.0; 4]),
            tf2d_size: (0, 0),
            tf2d_scale: 0.0,
            tf2d_on: false,
            pipelines: Mutex::new(Vec::new()),
        })
    }

    /// The LUT's buffer and each block's clearance under it: what changes with the TF.
    fn classify_blocks(
        gpu: &Gpu,
        lut: &Lut,
        block_ranges: &[(f32, f32)],
        block_counts: [usize; 3],
    ) -> (wgpu::Buffer, wgpu::Buffer) {
        let clear: Vec<u32> =
            blocks::clearance(&blocks::visible(block_ranges, lut), block_counts)
                .into_iter()
                .map(u32::from)
                .collect();
        let clearance = storage(gpu, "clearance", bytemuck::cast_slice(&clear));
        let entries: Vec<f32> = lut.entries().iter().flat_map(|v| v.to_array()).collect();
        (
            storage(gpu, "lut", bytemuck::cast_slice(&entries)),
            clearance,
        )
    }

    /// Takes a new transfer function: uploads its LUT and rebuilds the blocks' clearances
    /// from the ranges kept since the volume was uploaded (the volume stays on the GPU).
    pub fn set_lut(&mut self, lut: &Lut) -> Result<(), GpuError> {
        check_bytes(self.gpu, "the LUT", lut.len() as u64 * 16)?;
        let (buffer, clearance) = self.gpu.checked(|| {
            Ok(Self::classify_blocks(
                self.gpu,
                lut,
                &self.block_ranges,
                self.block_counts,
            ))
        })?;
        self.lut = buffer;
        self.lut_len = lut.len() as u32;
        self.clearance = clearance;
        self.tf2d_on = false;
        Ok(())
    }

    /// Takes a 2-D transfer function bound to this volume (`--tf2d`), which classifies in
    /// place of the LUT until [`RayCaster::set_lut`] gives another: its table, read as the
    /// CPU reads it, and the blocks' clearances under the largest α over g of each s.
    pub fn set_tf2d(&mut self, classifier: &GradientClassifier) -> Result<(), GpuError> {
        let table = &classifier.lut;
        let (n_s, n_g) = table.size();
        check_bytes(
            self.gpu,
            "the 2-D TF's table",
            table.entries().len() as u64 * 16,
        )?;
        let limit = self.gpu.device.limits().max_texture_dimension_2d;
        if n_s.max(n_g) > limit as usize {
            return Err(GpuError::TooWide {
                what: "the 2-D TF's table",
                size: n_s.max(n_g) as u32,
                limit,
            });
        }
        let largest = table.largest_alpha();
        let entries: Vec<f32> = table.entries().iter().flat_map(|v| v.to_array()).collect();
        let (buffer, clearance) = self.gpu.checked(|| {
            let (_, clearance) = Self::classify_blocks(
                self.gpu,
                &largest,
                &self.block_ranges,
                self.block_counts,
            );
            Ok((
                tf2d_texture(self.gpu, (n_s as u32, n_g as u32), &entries),
                clearance,
            ))
        })?;
        self.tf2d = buffer;
        self.tf2d_size = (n_s as u32, n_g as u32);
        self.tf2d_scale = classifier.scale.unwrap_or(0.0);
        self.clearance = clearance;
        self.tf2d_on = true;
        Ok(())
    }

    /// Takes the pre-integration table for `--classification preintegrated` (built for the
    /// TF of the LUT given, [`crate::preintegration::PreIntegrated`]); the lookup and the
    /// length correction are the CPU's.
    pub fn set_table(&mut self, table: &PreIntegrated) -> Result<(), GpuError> {
        let bytes = table.entries().len() as u64 * 16;
        check_bytes(self.gpu, "the pre-integration table", bytes)?;
        let entries: Vec<f32> = table.entries().iter().flat_map(|v| v.to_array()).collect();
        self.table = self
            .gpu
            .checked(|| Ok(storage(self.gpu, "table", bytemuck::cast_slice(&entries))))?;
        self.table_side = table.side() as u32;
        self.table_length = table.length();
        Ok(())
    }

    /// This ray caster with empty-space skipping off: every segment is sampled (the image
    /// is the same; the skipping test compares the two).
    pub fn without_skipping(mut self) -> RayCaster<'g> {
        self.skipping = false;
        self
    }

    /// Draws `settings` for `camera` and reads the image back (background included), or says
    /// which setting it does not draw ([`RenderSettings::raycaster_limitation`]).
    pub fn render(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Image, GpuError> {
        if let Some(flag) = settings.raycaster_limitation() {
            return Err(GpuError::Unsupported(format!(
                "{flag} (the ray caster does not draw it yet)"
            )));
        }
        if self.tf2d_on
            && (!matches!(settings.mode, Mode::Composite | Mode::Absorption)
                || settings.classification == Classification::PreIntegrated)
        {
            return Err(GpuError::Unsupported(
                "a 2-D TF outside composite and absorption with post- or pre-classification"
                    .into(),
            ));
        }
        if settings.classification == Classification::PreIntegrated && self.table_side < 2 {
            return Err(GpuError::Unsupported(
                "pre-integrated classification without its table (RayCaster::set_table)".into(),
            ));
        }
        self.gpu.checked(|| self.render_unchecked(camera, settings))
    }

    /// [`RayCaster::render`] without the error scopes.
    fn render_unchecked(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Image, GpuError> {
        let gpu = self.gpu;
        let (w, h) = (camera.width, camera.height);
        let max_groups = gpu.device.limits().max_compute_workgroups_per_dimension;
        let side = w.max(h);
        if side.div_ceil(GROUP) > max_groups {
            return Err(GpuError::TooWide {
                what: "the image",
                size: side,
                limit: max_groups * GROUP,
            });
        }
        let pixels = w as u64 * h as u64;
        check_bytes(gpu, "the image", pixels * 16)?;
        // Each pixel's jitter offset, from the CPU's hash (a shader has no 64-bit integers).
        let offsets: Vec<f32> = match settings.jitter {
            Some(seed) => (0..h)
                .flat_map(|y| (0..w).map(move |x| jitter_offset(seed, x, y)))
                .collect(),
            None => vec![1.0],
        };
        let params = self.params(camera, settings);
        let uniforms = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("raycast params"),
            size: (params.len() * 4) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        gpu.queue
            .write_buffer(&uniforms, 0, bytemuck::cast_slice(&params));
        let offsets = storage(gpu, "jitter offsets", bytemuck::cast_slice(&offsets));
        let image = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("raycast image"),
            size: pixels * 16,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("raycast readback"),
            size: pixels * 16,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raycast"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.volume.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.lut.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: offsets.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: image.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: self.clearance.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: self.table.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 7,
                    resource: wgpu::BindingResource::TextureView(&self.tf2d),
                },
            ],
        });
        // One invocation per pixel, then the copy to the readback buffer and its map.
        let pipeline = self.pipeline(Variant::of(
            settings,
            self.skipping,
            self.bricked,
            self.tf2d_on,
        ));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(w.div_ceil(GROUP), h.div_ceil(GROUP), 1);
        }
        encoder.copy_buffer_to_buffer(&image, 0, &readback, 0, pixels * 16);
        gpu.queue.submit([encoder.finish()]);
        let slice = readback.slice(..);
        let data = super::map_read(gpu, &slice)?;
        let texels: &[[f32; 4]] = bytemuck::cast_slice(&data);
        let pixels = texels.iter().map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        drop(data);
        readback.unmap();
        Ok(Image {
            width: w,
            height: h,
            pixels,
        })
    }

    /// The pipeline of `variant`, made on first use.
    fn pipeline(&self, variant: Variant) -> wgpu::ComputePipeline {
        let mut pipelines = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = pipelines.iter().find(|(v, _)| *v == variant) {
            return p.clone();
        }
        let constants = variant.constants();
        let pipeline =
            self.gpu
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("raycast"),
                    layout: Some(&self.pipeline_layout),
                    module: &self.module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                });
        pipelines.push((variant, pipeline.clone()));
        pipeline
    }

    /// The shader's `Params`, word by word: eighteen vec4s, the ninth, tenth and fifteenth of
    /// u32.
    fn params(&self, camera: &Camera, s: &RenderSettings) -> Vec<u32> {
        let g = &self.grid;
        let dims = g.dims();
        let (hw, hh) = camera.half_extent;
        let perspective = camera.projection == Projection::Perspective;
        let (sr, su) = camera.columns.unwrap_or((0.0, 0.0));
        let v4 = |v: Vec3, w: f32| [v.x, v.y, v.z, w];
        let floats: [[f32; 4]; 8] = [
            v4(camera.eye, f32::from(u8::from(perspective))),
            v4(camera.right, hw),
            v4(camera.up, hh),
            v4(
                camera.forward,
                f32::from(u8::from(camera.columns.is_some())),
            ),
            v4(g.box_max(), g.delta0()),
            v4(g.spacing(), s.step_len(g.delta0())),
            v4(s.background, s.early_termination),
            [sr, su, s.rule.offset() as f32, MAX_SEGMENTS as f32],
        ];
        let iso = match s.mode {
            Mode::Threshold { iso } | Mode::ThresholdAccumulate { iso } => iso,
            _ => 0.0,
        };
        let phong = s.shading.map(|sh| sh.phong).unwrap_or_default();
        let light = match s.shading.map(|sh| sh.light) {
            Some(Light::Directional(d)) => [d.x, d.y, d.z, 1.0],
            _ => [0.0; 4],
        };
        let mut words: Vec<u32> = floats.iter().flatten().map(|f| f.to_bits()).collect();
        words.extend([dims[0] as u32, dims[1] as u32, dims[2] as u32, self.lut_len]);
        words.extend([
            camera.width,
            camera.height,
            self.table_side,
            self.tf2d_size.1,
        ]);
        let zero_gradient = self.zero_gradient;
        let g_ref = s.gradient_opacity.unwrap_or(1.0);
        let shading = [phong.n, zero_gradient, s.gradient.h, g_ref];
        let threshold = [iso, s.bisections as f32, self.table_length, self.tf2d_scale];
        for v in [
            [phong.i_a, phong.i_p, phong.k_d, phong.k_s],
            shading,
            light,
            threshold,
        ] {
            words.extend(v.map(f32::to_bits));
        }
        words.extend(self.block_counts.map(|n| n as u32));
        words.push(self.tf2d_size.0);
        let (lo, hi) = s
            .clip
            .crop
            .map_or((Vec3::ZERO, g.box_max()), |c| c.world(g));
        let plane = s
            .clip
            .plane
            .map_or([0.0; 4], |p| [p.normal.x, p.normal.y, p.normal.z, p.d]);
        for v in [v4(lo, 0.0), v4(hi, 0.0), plane] {
            words.extend(v.map(f32::to_bits));
        }
        words
    }
}

/// A read-only storage buffer holding `bytes`.
/// A 2-D TF's `size.0`×`size.1` table of RGBA `entries` (s fastest) as an Rgba32Float
/// texture, read by `textureLoad` (the shader weighs the taps, as the CPU does).
fn tf2d_texture(gpu: &Gpu, size: (u32, u32), entries: &[f32]) -> wgpu::TextureView {
    let texture = super::texture(
        gpu,
        wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: 1,
        },
        wgpu::TextureDimension::D2,
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
    );
    super::upload(gpu, &texture, bytemuck::cast_slice(entries), 16);
    texture.create_view(&Default::default())
}

fn storage(gpu: &Gpu, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.len().max(16) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    gpu.queue.write_buffer(&buffer, 0, bytes);
    buffer
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ray-casting shader parses and validates with naga; no device needed.
    #[test]
    fn shader_validates() {
        super::validate_wgsl(RAYCAST_WGSL, "raycast.wgsl").expect("raycast.wgsl validates");
    }

    /// A replacement march loop goes in where the ray caster calls its own, and its errors
    /// carry its own line numbers.
    #[test]
    fn a_march_loop_replaces_the_shaders() {
        let march = "fn march_ray(entry: vec3<f32>, dir: vec3<f32>, length: f32) -> vec3<f32> {\n    \
                     return background() * length;\n}\n";
        let source = super::march_shader(march).expect("the call is where it is expected");
        assert!(source.contains("colour = march_ray(") && !source.contains(super::MARCH_CALL));
        super::validate_wgsl(&source, "march.wgsl").expect("validates");
        let broken = march.replace("length;", "lenght;");
        let why = super::validate_wgsl(&super::march_shader(&broken).unwrap(), "march.wgsl")
            .unwrap_err();
        assert!(why.contains("march.wgsl:2:"), "{why}");
    }
}
