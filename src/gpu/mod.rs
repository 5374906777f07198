//! Hardware volume rendering by texture slicing with wgpu: the volume as a texture, proxy
//! polygons that sample it, the transfer function applied per fragment, and the polygons
//! blended by the fixed-function blender (lesson 7; book chapter "Hardware volume
//! rendering"; viewer panel "Hardware"). Shaders: `shaders/slicing.wgsl`.

use crate::camera::{Camera, Projection};
use crate::classification::{Classify, Lut};
use crate::gradient::GradientSettings;
use crate::reconstruction::Filter;
use crate::render::{Classification, Image};
use crate::slicing::{SlicePlanes, Slicing};
use crate::tf2d::GradientClassifier;
use crate::traversal::Order;
use crate::volume::ScalarField;
use glam::{Mat4, Vec3, Vec4};
use std::sync::{Arc, Mutex};
use thiserror::Error;

pub mod half_angle;
pub mod raycast;

/// The largest single texture or buffer the slicer allocates (1 GiB), whatever the device
/// reports: software drivers report more than the host can back.
pub const MAX_ALLOCATION: u64 = 1 << 30;

fn check_bytes(gpu: &Gpu, what: &'static str, bytes: u64) -> Result<(), GpuError> {
    let limit = gpu.device.limits().max_buffer_size.min(MAX_ALLOCATION);
    if bytes > limit {
        return Err(GpuError::TooManyBytes { what, bytes, limit });
    }
    Ok(())
}

/// The slicing shader, compiled into the crate, with the Phong terms it shares with the ray
/// caster (`shaders/phong.wgsl`) after it.
pub const SLICING_WGSL: &str = concat!(
    include_str!("../../shaders/slicing.wgsl"),
    include_str!("../../shaders/phong.wgsl")
);

/// Why the GPU path could not render.
#[derive(Debug, Error)]
pub enum GpuError {
    /// No adapter: no GPU and no software Vulkan driver.
    #[error(
        "no GPU adapter found ({0}); install a Vulkan driver (Mesa's lavapipe: apt-get install \
         mesa-vulkan-drivers libvulkan1) or use --backend cpu"
    )]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the GPU device could not be created: {0}")]
    Device(String),
    /// The volume does not fit the device's 3-D textures.
    #[error(
        "the volume's dims {dims:?} exceed this device's 3-D texture limit of {limit} texels per side"
    )]
    VolumeTooLarge {
        /// The volume's dims.
        dims: [usize; 3],
        /// The device's `max_texture_dimension_3d`.
        limit: u32,
    },
    /// The image or LUT does not fit the device's 2-D textures.
    #[error("{what} of {size} texels exceeds this device's 2-D texture limit of {limit}")]
    TooWide {
        /// "the image" or "the LUT".
        what: &'static str,
        /// The size asked for.
        size: u32,
        /// The device's `max_texture_dimension_2d`.
        limit: u32,
    },
    /// A texture or buffer larger than this device, or this crate's upload cap, allows.
    #[error(
        "{what} needs {bytes} bytes, more than the {limit} bytes this device allows in one allocation"
    )]
    TooManyBytes {
        /// What would be allocated.
        what: &'static str,
        /// Its size.
        bytes: u64,
        /// The limit: the device's `max_buffer_size`, at most [`MAX_ALLOCATION`].
        limit: u64,
    },
    /// A setting the slicer does not implement.
    #[error("the GPU slicer does not support {0}")]
    Unsupported(String),
    /// Reading the image back failed.
    #[error("reading the GPU image back failed: {0}")]
    Readback(String),
    /// The device is gone (a driver reset, an unplugged GPU, or [`Gpu::lose_device`]); open
    /// a new one.
    #[error("the GPU device was lost ({0})")]
    Lost(String),
    /// The device reported an error while drawing (a validation or out-of-memory error).
    #[error("the GPU reported an error: {0}")]
    Failed(String),
    /// A shader given to the GPU path does not compile: naga's message, with its lines.
    #[error("the shader does not compile:\n{0}")]
    Shader(String),
}

/// A device and queue with what the slicer needs to know about them. Make one with
/// [`Gpu::new`], or inject an existing device (the viewer's) with [`Gpu::from_device`].
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter name, driver and backend, for messages.
    pub info: String,
    /// The accumulation target: Rgba32Float where it blends (`FLOAT32_BLENDABLE`), else
    /// Rgba16Float.
    pub target_format: wgpu::TextureFormat,
    /// Why the device was lost, once it has been (set by its device-lost callback).
    lost: Arc<Mutex<Option<String>>>,
}

/// The default adapter (`WGPU_BACKEND` and friends are honoured), high-performance first.
fn default_adapter() -> Result<wgpu::Adapter, wgpu::RequestAdapterError> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let options = wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    };
    pollster::block_on(instance.request_adapter(&options))
}

impl Gpu {
    /// Opens the default adapter (`WGPU_BACKEND` and friends are honoured) and a device with
    /// its limits, asking for float32 blending where it exists.
    pub fn new() -> Result<Gpu, GpuError> {
        let adapter = default_adapter().map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let blend32 = adapter
            .features()
            .contains(wgpu::Features::FLOAT32_BLENDABLE);
        let desc = wgpu::DeviceDescriptor {
            label: Some("dvrlab"),
            required_features: if blend32 {
                wgpu::Features::FLOAT32_BLENDABLE
            } else {
                wgpu::Features::empty()
            },
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| GpuError::Device(e.to_string()))?;
        let i = adapter.get_info();
        let info = format!("{} ({}, {:?})", i.name, i.driver, i.backend);
        Ok(Gpu::from_device(device, queue, info))
    }

    /// The default adapter's name when it is a hardware GPU, not a software rasteriser such
    /// as lavapipe or llvmpipe; no device is opened. Where it is `Some`, the viewer draws with
    /// the GPU ray caster by default (a software one is slower than the CPU renderer).
    pub fn hardware_adapter() -> Option<String> {
        let info = default_adapter().ok()?.get_info();
        (info.device_type != wgpu::DeviceType::Cpu).then_some(info.name)
    }

    /// One device for the whole process, opened on first use (the figures and demos share
    /// it); `None` where no adapter opens.
    pub fn shared() -> Option<&'static Gpu> {
        Gpu::shared_or_why().ok()
    }

    /// [`Gpu::shared`], or why it could not be opened.
    pub fn shared_or_why() -> Result<&'static Gpu, &'static GpuError> {
        static GPU: std::sync::OnceLock<Result<Gpu, GpuError>> = std::sync::OnceLock::new();
        GPU.get_or_init(Gpu::new).as_ref()
    }

    /// Why the device was lost, or `None` while it works.
    pub fn lost(&self) -> Option<String> {
        self.lost.lock().map_or(None, |l| l.clone())
    }

    /// Destroys the device, as a driver reset or an unplugged GPU would: every later draw
    /// answers [`GpuError::Lost`]. For tests of the fallback, and demonstrations of it.
    pub fn lose_device(&self) {
        self.device.destroy();
    }

    /// Runs `draw` inside validation and out-of-memory error scopes: an error the device
    /// reports becomes [`GpuError::Failed`], a lost device [`GpuError::Lost`], never a panic.
    fn checked<T>(&self, draw: impl FnOnce() -> Result<T, GpuError>) -> Result<T, GpuError> {
        if let Some(why) = self.lost() {
            return Err(GpuError::Lost(why));
        }
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let result = draw();
        let errors = [
            pollster::block_on(validation.pop()),
            pollster::block_on(memory.pop()),
        ];
        if let Some(why) = self.lost() {
            return Err(GpuError::Lost(why));
        }
        match errors.into_iter().flatten().next() {
            Some(e) => Err(GpuError::Failed(e.to_string())),
            None => result,
        }
    }

    /// Wraps an existing device; the target format follows its features. Its device-lost
    /// callback and uncaptured-error handler become this wrapper's (errors outside the
    /// slicer's scopes are reported to stderr instead of panicking).
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, info: String) -> Gpu {
        let lost = Arc::new(Mutex::new(None));
        let flag = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut l) = flag.lock() {
                *l = Some(if message.is_empty() {
                    format!("{reason:?}")
                } else {
                    format!("{reason:?}: {message}")
                });
            }
        });
        device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            eprintln!("dvrlab: GPU error outside a draw: {e}");
        }));
        let target_format = if device
            .features()
            .contains(wgpu::Features::FLOAT32_BLENDABLE)
        {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        };
        Gpu {
            device,
            queue,
            info,
            target_format,
            lost,
        }
    }
}

/// The accumulation target the blender composites into.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Target {
    /// Rgba32Float where it blends, else Rgba16Float ([`Gpu::target_format`]).
    Float,
    /// Rgba8Unorm: every blend rounds to 1/255, so low opacities accumulate error (the
    /// quantization lesson).
    Unorm8,
}

/// What the slicer draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceSettings {
    /// View-aligned (3-D texture) or axis-aligned (2-D stack) slices.
    pub slicing: Slicing,
    /// Number of slices.
    pub slices: u32,
    /// Nearest or trilinear (bilinear within 2-D slices).
    pub filter: Filter,
    /// Post- or pre-classification.
    pub classification: Classification,
    /// Blending order.
    pub order: Order,
    /// Background I₀, added after readback as C + (1 − A)·I₀.
    pub background: Vec3,
    /// The accumulation target.
    pub target: Target,
    /// The crop box and clipping plane (fragments outside are discarded; no cap).
    pub clip: crate::clipping::Clip,
    /// Phong shading (3-D slicing, post-classification), or none.
    pub shading: Option<crate::render::Shading>,
    /// The gradient that shading reads (central or forward differences; its filter must be
    /// `filter`).
    pub gradient: GradientSettings,
    /// Volumetric shadows (with shading) by half-angle slicing ([`half_angle`]): the planes
    /// are then [`crate::shadows::half_angle_planes`], drawn in order from the light, and
    /// `order` is theirs.
    pub shadows: bool,
}

impl SliceSettings {
    /// What the slicer draws of `settings` (filter, classification, order, background,
    /// clipping, shading and shadows) on `slices` planes of `slicing`, into the float target.
    pub fn of(
        settings: &crate::render::RenderSettings,
        slicing: Slicing,
        slices: u32,
    ) -> SliceSettings {
        SliceSettings {
            slicing,
            slices,
            filter: settings.filter,
            classification: settings.classification,
            order: settings.order,
            background: settings.background,
            target: Target::Float,
            clip: settings.clip,
            shading: settings.shading,
            gradient: settings.gradient,
            shadows: settings.shadows,
        }
    }
}

/// The clip-space transform of `camera`: x and y map the image plane's half extents to ±1
/// (y up, row 0 at the top) and depth over the box to [0, 1].
pub fn clip_from_world(camera: &Camera, box_max: Vec3) -> Mat4 {
    let (hw, hh) = camera.half_extent;
    let (r, u, f, e) = (camera.right, camera.up, camera.forward, camera.eye);
    let mut near = f32::INFINITY;
    let mut far = f32::NEG_INFINITY;
    for corner in crate::camera::box_corners(Vec3::ZERO, box_max) {
        let d = f.dot(corner - e);
        (near, far) = (near.min(d), far.max(d));
    }
    let row = |v: Vec3, w: f32| Vec4::new(v.x, v.y, v.z, w);
    let rows = match camera.projection {
        Projection::Orthographic => {
            let (n, fa) = (near - 1.0, far + 1.0);
            [
                row(r / hw, -r.dot(e) / hw),
                row(u / hh, -u.dot(e) / hh),
                row(f / (fa - n), -(f.dot(e) + n) / (fa - n)),
                Vec4::W,
            ]
        }
        Projection::Perspective => {
            let (n, fa) = ((0.5 * near).max(1e-4), 1.5 * far + 1.0);
            let k = fa / (fa - n);
            [
                row(r / hw, -r.dot(e) / hw),
                row(u / hh, -u.dot(e) / hh),
                row(f * k, -f.dot(e) * k - fa * n / (fa - n)),
                row(f, -f.dot(e)),
            ]
        }
    };
    Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose()
}

fn texture(
    gpu: &Gpu,
    size: wgpu::Extent3d,
    dim: wgpu::TextureDimension,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: dim,
        format,
        usage,
        view_formats: &[],
    })
}

fn upload(gpu: &Gpu, tex: &wgpu::Texture, bytes: &[u8], bytes_per_texel: u32) {
    let size = tex.size();
    gpu.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(size.width * bytes_per_texel),
            rows_per_image: Some(size.height),
        },
        size,
    );
}

// ANCHOR: blend
/// The blend state that makes the blender composite: front to back is the lecture's
/// C_dst ← C_dst + (1 − α_dst)·C_src on premultiplied fragments; back to front is "over",
/// C_dst ← C_src + (1 − α_src)·C_dst. Both apply to alpha alike.
pub fn blend_state(order: Order) -> wgpu::BlendState {
    let component = match order {
        Order::FrontToBack => wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        },
        Order::BackToFront => wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
    };
    wgpu::BlendState {
        color: component,
        alpha: component,
    }
}
// ANCHOR_END: blend

/// Size of the shader's `Params` uniform: a 4×4 matrix, four `vec4<f32>`, two `vec4<u32>`,
/// four more `vec4<f32>`; then the light's 4×4 matrix, five `vec4<f32>` and a `vec4<u32>`.
const PARAMS_BYTES: u64 = 64 + 4 * 16 + 2 * 16 + 16 + 3 * 16 + 64 + 5 * 16 + 16;

/// What classifies the fragments: a LUT (post- or pre-classification) or a pre-integration
/// table, uploaded into the same 2-D texture binding (n×1 or n×n).
enum Classes<'a> {
    Lut(&'a Lut),
    Table(&'a crate::preintegration::PreIntegrated),
    /// A 2-D TF's n_s×n_g table and what its g is made with.
    Tf2d(&'a GradientClassifier, GradientSettings),
}

/// A 2-D TF on the slicer: its table's entries along g, g₉₉.₅ (0: every g is 0), and the
/// gradient's step h (voxels) and scheme (forward differences, else central).
#[derive(Clone, Copy)]
struct SlicerTf2d {
    n_g: u32,
    scale: f32,
    h: f32,
    forward: bool,
    /// The gradient's filter, which must be the render's (the shader has one reconstruction).
    filter: Filter,
}

/// A volume and LUT uploaded once, with the slicing pipelines for both blending orders;
/// [`SliceRenderer::render`] then draws any camera and slice count.
pub struct SliceRenderer<'g> {
    gpu: &'g Gpu,
    grid: crate::volume::Grid,
    lut_len: u32,
    /// Pre-integrated: the table's segment length in world units.
    table_length: f32,
    classification: Classification,
    /// The 2-D TF that classifies the fragments, if one does.
    tf2d: Option<SlicerTf2d>,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    layout: wgpu::BindGroupLayout,
    volume_view: wgpu::TextureView,
    lut_view: wgpu::TextureView,
    /// The volume's texels (s, or premultiplied RGBA), kept to build the 2-D stacks.
    texels: Vec<f32>,
    format: wgpu::TextureFormat,
    /// Bind groups with the 2-D stack along x, y or z, built when first drawn.
    stacks: [std::sync::OnceLock<wgpu::BindGroup>; 3],
    /// Indexed by `[Target as usize][Order as usize]`.
    pipelines: [[wgpu::RenderPipeline; 2]; 2],
    /// Half-angle slicing's light pass, into a [`Gpu::target_format`] light buffer.
    light_pipeline: wgpu::RenderPipeline,
    /// The 1×1 stand-in bound where no light buffer is read.
    no_light: wgpu::TextureView,
    /// The same stand-in where no 2-D stack is read.
    no_stack: wgpu::TextureView,
    /// The field's zero-gradient guard ([`crate::gradient::zero_gradient`]), s per world unit.
    zero_gradient: f32,
}

impl<'g> SliceRenderer<'g> {
    /// Uploads `field` (as s, or classified at the nodes for pre-classification) and `lut`
    /// (post- and pre-classification; [`SliceRenderer::preintegrated`] for pre-integrated).
    /// Sizes are checked against the device's limits before anything is allocated on it.
    pub fn new(
        gpu: &'g Gpu,
        field: &ScalarField,
        lut: &Lut,
        classification: Classification,
    ) -> Result<SliceRenderer<'g>, GpuError> {
        if classification == Classification::PreIntegrated {
            return Err(GpuError::Unsupported(
                "pre-integrated classification without a table (use SliceRenderer::preintegrated)"
                    .into(),
            ));
        }
        gpu.checked(|| Self::upload(gpu, field, Classes::Lut(lut), classification))
    }

    /// Uploads `field` as s and the pre-integration `table` (an n×n Rgba32Float texture) for
    /// pre-integrated classification on the 3-D slicer: each fragment reads s here and where
    /// its ray meets the next slice, and the table entry of that pair, corrected for the
    /// segment's length as the CPU does ([`crate::preintegration`]).
    pub fn preintegrated(
        gpu: &'g Gpu,
        field: &ScalarField,
        table: &crate::preintegration::PreIntegrated,
    ) -> Result<SliceRenderer<'g>, GpuError> {
        gpu.checked(|| {
            Self::upload(
                gpu,
                field,
                Classes::Table(table),
                Classification::PreIntegrated,
            )
        })
    }

    /// Uploads `field` as s and a 2-D TF bound to it (its n_s×n_g table as the LUT texture)
    /// for the 3-D slicer: each fragment reconstructs s and its gradient by `gradient` (central
    /// or forward differences with the render's filter; Sobel is refused) and reads the table
    /// as the CPU does. Post-classification only.
    pub fn tf2d(
        gpu: &'g Gpu,
        field: &ScalarField,
        classifier: &GradientClassifier,
        gradient: &GradientSettings,
    ) -> Result<SliceRenderer<'g>, GpuError> {
        if gradient.estimator == crate::gradient::Estimator::Sobel {
            return Err(GpuError::Unsupported(
                "Sobel gradients for a 2-D TF (central and forward differences only)".into(),
            ));
        }
        gpu.checked(|| {
            Self::upload(
                gpu,
                field,
                Classes::Tf2d(classifier, *gradient),
                Classification::Post,
            )
        })
    }

    /// Long because it builds everything a renderer holds at once — the textures, the TF row or
    /// table, the uniforms and both pipelines — from the one layout they share.
    fn upload(
        gpu: &'g Gpu,
        field: &ScalarField,
        classes: Classes,
        classification: Classification,
    ) -> Result<SliceRenderer<'g>, GpuError> {
        let (lut_len, lut_rows, lut_data, table_length): (usize, usize, Vec<f32>, f32) =
            match classes {
                Classes::Lut(lut) => (
                    lut.len(),
                    1,
                    lut.entries().iter().flat_map(|v| v.to_array()).collect(),
                    0.0,
                ),
                Classes::Table(t) => {
                    let n = t.side();
                    check_bytes(gpu, "the pre-integration table", (n * n * 16) as u64)?;
                    let data = t.entries().iter().flat_map(|v| v.to_array()).collect();
                    (n, n, data, t.length() * field.grid().delta0())
                }
                Classes::Tf2d(c, _) => {
                    let (n_s, n_g) = c.lut.size();
                    check_bytes(gpu, "the 2-D TF's table", (n_s * n_g * 16) as u64)?;
                    if n_g as u32 > gpu.device.limits().max_texture_dimension_2d {
                        return Err(GpuError::TooWide {
                            what: "the 2-D TF's table",
                            size: n_g as u32,
                            limit: gpu.device.limits().max_texture_dimension_2d,
                        });
                    }
                    let data = c.lut.entries().iter().flat_map(|v| v.to_array()).collect();
                    (n_s, n_g, data, 0.0)
                }
            };
        let tf2d = match classes {
            Classes::Tf2d(c, g) => Some(SlicerTf2d {
                n_g: c.lut.size().1 as u32,
                scale: c.scale.unwrap_or(0.0),
                h: g.h,
                forward: g.estimator == crate::gradient::Estimator::Forward,
                filter: g.filter,
            }),
            _ => None,
        };
        let grid = *field.grid();
        let dims = grid.dims();
        let limits = gpu.device.limits();
        if dims
            .iter()
            .any(|&d| d > limits.max_texture_dimension_3d as usize)
        {
            return Err(GpuError::VolumeTooLarge {
                dims,
                limit: limits.max_texture_dimension_3d,
            });
        }
        if lut_len as u32 > limits.max_texture_dimension_2d {
            let limit = limits.max_texture_dimension_2d;
            return Err(GpuError::TooWide {
                what: "the LUT",
                size: lut_len as u32,
                limit,
            });
        }
        let pre = classification == Classification::Pre;
        let voxels = (dims[0] * dims[1] * dims[2]) as u64;
        check_bytes(gpu, "the volume texture", voxels * if pre { 16 } else { 4 })?;
        // The volume: s (empty voxels as −1), or premultiplied RGBA classified at the nodes.
        let extent = wgpu::Extent3d {
            width: dims[0] as u32,
            height: dims[1] as u32,
            depth_or_array_layers: dims[2] as u32,
        };
        let (format, texel, texels): (_, u32, Vec<f32>) = if pre {
            let rgba: Vec<f32> = field
                .values()
                .iter()
                .flat_map(|&s| {
                    let Classes::Lut(lut) = classes else {
                        unreachable!("pre-classification classifies with a LUT")
                    };
                    let v = lut.classify(s);
                    [v.x * v.w, v.y * v.w, v.z * v.w, v.w]
                })
                .collect();
            (wgpu::TextureFormat::Rgba32Float, 16, rgba)
        } else {
            let s: Vec<f32> = field
                .values()
                .iter()
                .map(|&s| if s.is_nan() { -1.0 } else { s })
                .collect();
            (wgpu::TextureFormat::R32Float, 4, s)
        };
        let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
        let volume = texture(gpu, extent, wgpu::TextureDimension::D3, format, usage);
        upload(gpu, &volume, bytemuck::cast_slice(&texels), texel);
        let lut_size = wgpu::Extent3d {
            width: lut_len as u32,
            height: lut_rows as u32,
            depth_or_array_layers: 1,
        };
        let lut_tex = texture(
            gpu,
            lut_size,
            wgpu::TextureDimension::D2,
            wgpu::TextureFormat::Rgba32Float,
            usage,
        );
        upload(gpu, &lut_tex, bytemuck::cast_slice(&lut_data), 16);

        let uniforms = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: PARAMS_BYTES,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // Pipeline.
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("slicing.wgsl"),
                source: wgpu::ShaderSource::Wgsl(SLICING_WGSL.into()),
            });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty,
            count: None,
        };
        let tex_entry = |binding, dim| {
            entry(
                binding,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: dim,
                    multisampled: false,
                },
            )
        };
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: None,
                entries: &[
                    entry(
                        0,
                        wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: None,
                        },
                    ),
                    tex_entry(1, wgpu::TextureViewDimension::D3),
                    tex_entry(2, wgpu::TextureViewDimension::D2),
                    tex_entry(3, wgpu::TextureViewDimension::D2Array),
                    tex_entry(4, wgpu::TextureViewDimension::D2),
                ],
            });
        let volume_view = volume.create_view(&Default::default());
        let lut_view = lut_tex.create_view(&Default::default());
        // 3-D slicing binds a 1×1×1 stand-in for the 2-D stack.
        let one = wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: 1,
        };
        let dummy = texture(gpu, one, wgpu::TextureDimension::D2, format, usage);
        let dummy_view = dummy.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let no_light = dummy.create_view(&Default::default());
        let bind_group = bind(
            gpu,
            &layout,
            &uniforms,
            [&volume_view, &lut_view, &dummy_view, &no_light],
        );
        let pipeline_layout =
            gpu.device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: None,
                    bind_group_layouts: &[Some(&layout)],
                    immediate_size: 0,
                });
        let make_pipeline = |order: Order, format: wgpu::TextureFormat, light_pass: bool| {
            gpu.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(if light_pass { "light pass" } else { "slicing" }),
                    layout: Some(&pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some(if light_pass { "vs_light" } else { "vs_main" }),
                        compilation_options: Default::default(),
                        buffers: &[Some(wgpu::VertexBufferLayout {
                            array_stride: 16,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32],
                        })],
                    },
                    primitive: wgpu::PrimitiveState {
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: None,
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some(if light_pass { "fs_light" } else { "fs_main" }),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format,
                            blend: Some(blend_state(order)),
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        };
        let pipelines = [gpu.target_format, wgpu::TextureFormat::Rgba8Unorm].map(|format| {
            [Order::FrontToBack, Order::BackToFront].map(|o| make_pipeline(o, format, false))
        });
        let light_pipeline = make_pipeline(Order::FrontToBack, gpu.target_format, true);
        Ok(SliceRenderer {
            gpu,
            grid,
            lut_len: lut_len as u32,
            table_length,
            classification,
            tf2d,
            uniforms,
            bind_group,
            layout,
            volume_view,
            lut_view,
            texels,
            format,
            stacks: Default::default(),
            pipelines,
            light_pipeline,
            no_light,
            no_stack: dummy_view,
            zero_gradient: crate::gradient::zero_gradient(field),
        })
    }

    /// Draws the slices of `settings` for `camera` and reads the image back (background
    /// added). The slices are [`SlicePlanes::new`]'s for the camera, or with shadows
    /// half-angle slicing's ([`crate::render::slicer_planes`] gives either), so
    /// [`crate::render::render`] with the same planes samples exactly the same points.
    /// Returns the image and the slice count.
    pub fn render(
        &self,
        camera: &Camera,
        settings: &SliceSettings,
    ) -> Result<(Image, u32), GpuError> {
        self.gpu.checked(|| self.render_unchecked(camera, settings))
    }

    /// [`SliceRenderer::render`] without the error scopes.
    ///
    /// Long because it is one frame, encoded in the order the GPU runs it: the uniforms, the
    /// slices drawn, the copy to the readback buffer and its map.
    fn render_unchecked(
        &self,
        camera: &Camera,
        settings: &SliceSettings,
    ) -> Result<(Image, u32), GpuError> {
        let gpu = self.gpu;
        let grid = &self.grid;
        let dims = grid.dims();
        let max2d = gpu.device.limits().max_texture_dimension_2d;
        let side = camera.width.max(camera.height);
        if side > max2d {
            return Err(GpuError::TooWide {
                what: "the image",
                size: side,
                limit: max2d,
            });
        }
        if !matches!(settings.filter, Filter::Nearest | Filter::Trilinear) {
            let name = settings.filter.name();
            return Err(GpuError::Unsupported(format!(
                "the {name} filter (nearest and trilinear only)"
            )));
        }
        if settings.clip.cap {
            return Err(GpuError::Unsupported(
                "a capped clipping plane (the CPU draws caps)".into(),
            ));
        }
        if settings.classification != self.classification {
            return Err(GpuError::Unsupported(
                "changing the classification of an uploaded volume".into(),
            ));
        }
        if self.tf2d.is_some_and(|t| t.filter != settings.filter) {
            return Err(GpuError::Unsupported(
                "a 2-D TF whose gradient filter is not the render's".into(),
            ));
        }
        if self.tf2d.is_some() && settings.slicing == crate::slicing::Slicing::AxisAligned {
            return Err(GpuError::Unsupported(
                "a 2-D TF on the 2-D slicer (use 3-D slicing)".into(),
            ));
        }
        if self.classification == Classification::PreIntegrated
            && settings.slicing == crate::slicing::Slicing::AxisAligned
        {
            return Err(GpuError::Unsupported(
                "pre-integrated classification on the 2-D slicer (use 3-D slicing)".into(),
            ));
        }
        if let Some(why) = self.lighting_limitation(settings) {
            return Err(GpuError::Unsupported(why.into()));
        }
        let box_max = grid.box_max();
        // With shadows, half-angle planes in order from the light; else the slicing's own.
        let to_light = settings
            .shading
            .filter(|_| settings.shadows)
            .map(|shading| shading.shadow_light(camera));
        let (planes, order) = match to_light {
            Some(l) => crate::shadows::half_angle_planes(camera, l, box_max, settings.slices)
                .ok_or_else(|| {
                GpuError::Unsupported("shadows from a zero light direction".into())
            })?,
            None => (
                SlicePlanes::new(settings.slicing, camera, box_max, dims, settings.slices),
                settings.order,
            ),
        };
        let eps = Vec3::splat(crate::slicing::FACE_MARGIN * grid.delta0());
        let light = to_light.map(|l| {
            let side = half_angle::MAX_LIGHT_SIDE.min(max2d);
            let frame = half_angle::LightFrame::new(
                l.normalize(),
                -eps,
                box_max + eps,
                grid.delta0(),
                side,
            );
            (l.normalize(), frame)
        });
        let bytes = self.params(camera, settings, &planes, light.as_ref());
        gpu.queue.write_buffer(&self.uniforms, 0, &bytes);

        // Proxy geometry: each plane's polygon as a triangle fan, in drawing order, and each
        // plane's range of vertices.
        let mut vertices: Vec<f32> = Vec::new();
        let mut ranges = Vec::new();
        let drawn: Vec<u32> = match order {
            Order::FrontToBack => (0..planes.count).collect(),
            Order::BackToFront => (0..planes.count).rev().collect(),
        };
        for k in drawn {
            // Grown by FACE_MARGIN so that pixel centres exactly on a face are covered.
            let poly = planes.polygon_in(k, -eps, box_max + eps);
            let first = (vertices.len() / 4) as u32;
            // Each vertex: the world point, and the plane's weight (its share of the spacing).
            for i in 1..poly.len().saturating_sub(1) {
                for p in [poly[0], poly[i], poly[i + 1]] {
                    vertices.extend(p.extend(planes.weight(k)).to_array());
                }
            }
            let last = (vertices.len() / 4) as u32;
            if last > first {
                ranges.push(first..last);
            }
        }
        let vertex_count = (vertices.len() / 4) as u32;
        let vertex_buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slices"),
            size: (vertices.len().max(4) * 4) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        gpu.queue
            .write_buffer(&vertex_buffer, 0, bytemuck::cast_slice(&vertices));

        // Draw into the float target cleared to (0,0,0,0), then copy it out.
        let (w, h) = (camera.width, camera.height);
        let format = match settings.target {
            Target::Float => gpu.target_format,
            Target::Unorm8 => wgpu::TextureFormat::Rgba8Unorm,
        };
        let target_size = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        };
        let texel_bytes = match format {
            wgpu::TextureFormat::Rgba32Float => 16,
            wgpu::TextureFormat::Rgba16Float => 8,
            _ => 4,
        };
        // copy_texture_to_buffer needs rows padded to a multiple of 256 bytes.
        let row_bytes = (w * texel_bytes).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        check_bytes(gpu, "the image", (w * h) as u64 * texel_bytes as u64)?;
        check_bytes(gpu, "the readback buffer", row_bytes as u64 * h as u64)?;
        let target = texture(
            gpu,
            target_size,
            wgpu::TextureDimension::D2,
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let target_view = target.create_view(&Default::default());
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (row_bytes * h) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let eye_pipeline = &self.pipelines[settings.target as usize][order as usize];
        match light {
            None => {
                let mut pass = begin_pass(&mut encoder, &target_view, true);
                pass.set_pipeline(eye_pipeline);
                let group = match planes.snap_axis {
                    Some(axis) => self.stack(axis),
                    None => &self.bind_group,
                };
                pass.set_bind_group(0, group, &[]);
                pass.set_vertex_buffer(0, vertex_buffer.slice(..));
                pass.draw(0..vertex_count, 0..1);
            }
            Some((_, frame)) => {
                // Half-angle slicing: each plane into the eye buffer, lit by the light buffer,
                // then into the light buffer, seen from the light.
                let (lw, lh) = frame.size;
                let light_texel = match gpu.target_format {
                    wgpu::TextureFormat::Rgba32Float => 16,
                    _ => 8,
                };
                check_bytes(gpu, "the light buffer", lw as u64 * lh as u64 * light_texel)?;
                let light_buffer = texture(
                    gpu,
                    wgpu::Extent3d {
                        width: lw,
                        height: lh,
                        depth_or_array_layers: 1,
                    },
                    wgpu::TextureDimension::D2,
                    gpu.target_format,
                    wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING,
                );
                let light_view = light_buffer.create_view(&Default::default());
                let lit = bind(
                    gpu,
                    &self.layout,
                    &self.uniforms,
                    [
                        &self.volume_view,
                        &self.lut_view,
                        &self.no_stack,
                        &light_view,
                    ],
                );
                drop(begin_pass(&mut encoder, &target_view, true));
                drop(begin_pass(&mut encoder, &light_view, true));
                for range in ranges {
                    {
                        let mut pass = begin_pass(&mut encoder, &target_view, false);
                        pass.set_pipeline(eye_pipeline);
                        pass.set_bind_group(0, &lit, &[]);
                        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
                        pass.draw(range.clone(), 0..1);
                    }
                    let mut pass = begin_pass(&mut encoder, &light_view, false);
                    pass.set_pipeline(&self.light_pipeline);
                    pass.set_bind_group(0, &self.bind_group, &[]);
                    pass.set_vertex_buffer(0, vertex_buffer.slice(..));
                    pass.draw(range, 0..1);
                }
            }
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &target,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row_bytes),
                    rows_per_image: Some(h),
                },
            },
            target_size,
        );
        gpu.queue.submit([encoder.finish()]);
        let slice = readback.slice(..);
        let data = map_read(gpu, &slice)?;
        let mut pixels = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            let row =
                &data[(y * row_bytes) as usize..(y * row_bytes + w * texel_bytes) as usize];
            for x in 0..w as usize {
                let texel = &row[x * texel_bytes as usize..(x + 1) * texel_bytes as usize];
                let c: [f32; 4] = match texel_bytes {
                    16 => bytemuck::pod_read_unaligned(texel),
                    8 => {
                        let halves: [u16; 4] = bytemuck::pod_read_unaligned(texel);
                        halves.map(|v| half::f16::from_bits(v).to_f32())
                    }
                    _ => [0, 1, 2, 3].map(|i| texel[i] as f32 / 255.0),
                };
                // The background enters once: C + (1 − A)·I₀.
                pixels.push(Vec3::new(c[0], c[1], c[2]) + (1.0 - c[3]) * settings.background);
            }
        }
        drop(data);
        readback.unmap();
        Ok((
            Image {
                width: w,
                height: h,
                pixels,
            },
            planes.count,
        ))
    }
}

impl SliceRenderer<'_> {
    /// Why this renderer cannot shade `settings`, or `None` (also where nothing is shaded).
    fn lighting_limitation(&self, settings: &SliceSettings) -> Option<&'static str> {
        use crate::gradient::Estimator;
        settings.shading?;
        let g = settings.gradient;
        if settings.slicing == Slicing::AxisAligned {
            Some("shading on the 2-D slicer (use 3-D slicing)")
        } else if self.classification != Classification::Post {
            Some("shading pre-classified or pre-integrated slices (post-classification only)")
        } else if g.estimator == Estimator::Sobel {
            Some("Sobel gradients for shading (central and forward differences only)")
        } else if g.filter != settings.filter {
            Some("a shading gradient whose filter is not the render's")
        } else if self
            .tf2d
            .is_some_and(|t| t.h != g.h || t.forward != (g.estimator == Estimator::Forward))
        {
            Some("a 2-D TF whose gradient is not the one shading reads")
        } else {
            None
        }
    }

    /// The uniforms of a frame, laid out as `Params` in the shader; `light` is half-angle
    /// slicing's light (unit, toward it) and light buffer.
    fn params(
        &self,
        camera: &Camera,
        settings: &SliceSettings,
        planes: &SlicePlanes,
        light: Option<&(Vec3, half_angle::LightFrame)>,
    ) -> Vec<u8> {
        let grid = &self.grid;
        let dims = grid.dims();
        let box_max = grid.box_max();
        let sp = grid.spacing();
        let perspective = camera.projection == Projection::Perspective;
        let mut floats: Vec<f32> = clip_from_world(camera, box_max).to_cols_array().to_vec();
        floats.extend(
            camera
                .eye
                .extend(if perspective { 1.0 } else { 0.0 })
                .to_array(),
        );
        floats.extend(camera.forward.extend(planes.spacing).to_array());
        floats.extend(planes.normal.extend(grid.delta0()).to_array());
        floats.extend(
            sp.extend(if planes.snap_axis.is_some() { 1.0 } else { 0.0 })
                .to_array(),
        );
        let mut bytes: Vec<u8> = bytemuck::cast_slice(&floats).to_vec();
        let uints = [
            dims[0] as u32,
            dims[1] as u32,
            dims[2] as u32,
            self.lut_len,
            (settings.filter == Filter::Trilinear) as u32,
            match (self.classification, self.tf2d) {
                (_, Some(_)) => 3,
                (Classification::Post, None) => 0,
                (Classification::Pre, None) => 1,
                (Classification::PreIntegrated, None) => 2,
            },
            planes.snap_axis.unwrap_or(0) as u32,
            self.tf2d.map_or(0, |t| t.n_g),
        ];
        bytes.extend_from_slice(bytemuck::cast_slice(&uints));
        // The gradient's step and scheme: shading's, which a 2-D TF's must then equal.
        let forward = |e| f32::from(u8::from(e == crate::gradient::Estimator::Forward));
        let (scale, h, fwd) = match (settings.shading, self.tf2d) {
            (Some(_), t) => (
                t.map_or(0.0, |t| t.scale),
                settings.gradient.h,
                forward(settings.gradient.estimator),
            ),
            (None, Some(t)) => (t.scale, t.h, f32::from(u8::from(t.forward))),
            (None, None) => (0.0, 1.0, 0.0),
        };
        bytes.extend_from_slice(bytemuck::cast_slice(&[self.table_length, scale, h, fwd]));
        // Clipping: fragments outside the crop box or the kept half-space are discarded.
        // The crop box grown by the face margin, as the proxy polygons are (and as the CPU's
        // plane sampling grows it): a slice exactly on a crop face is kept.
        let margin = Vec3::splat(crate::slicing::FACE_MARGIN * grid.delta0());
        let (crop_lo, crop_hi) = settings.clip.crop.map_or((Vec3::ZERO, Vec3::ZERO), |c| {
            let (lo, hi) = c.world(grid);
            (lo - margin, hi + margin)
        });
        let plane = settings.clip.plane;
        let n = plane.map_or(Vec3::ZERO, |p| p.normal);
        let flag = |on: bool| if on { 1.0 } else { 0.0 };
        let mut floats = vec![];
        floats.extend(
            crop_lo
                .extend(flag(settings.clip.crop.is_some()))
                .to_array(),
        );
        floats.extend(crop_hi.extend(flag(plane.is_some())).to_array());
        floats.extend(n.extend(plane.map_or(0.0, |p| p.d)).to_array());
        // Lighting: the light buffer's transforms, the light, Phong's coefficients, the guard
        // and the light's path through a slab.
        let frame = light.map(|(_, f)| *f);
        floats.extend(
            frame
                .map_or(Mat4::IDENTITY, |f| f.clip_from_world)
                .to_cols_array(),
        );
        floats.extend(frame.map_or(Vec4::ZERO, |f| f.u).to_array());
        floats.extend(frame.map_or(Vec4::ZERO, |f| f.v).to_array());
        let phong = settings.shading.map(|s| s.phong).unwrap_or_default();
        floats.extend(match settings.shading.map(|s| s.light) {
            Some(crate::illumination::Light::Directional(d)) => d.extend(1.0).to_array(),
            _ => [0.0; 4],
        });
        floats.extend([phong.i_a, phong.i_p, phong.k_d, phong.k_s]);
        let path = light.map_or(0.0, |(l, _)| {
            planes.spacing / planes.normal.dot(*l).abs().max(1e-6) / grid.delta0()
        });
        floats.extend([phong.n, self.zero_gradient, path, 0.0]);
        bytes.extend_from_slice(bytemuck::cast_slice(&floats));
        let lighting = [
            settings.shading.is_some() as u32,
            light.is_some() as u32,
            phong.two_sided as u32,
            0,
        ];
        bytes.extend_from_slice(bytemuck::cast_slice(&lighting));
        debug_assert_eq!(bytes.len() as u64, PARAMS_BYTES);
        bytes
    }
}

/// A render pass into `view` that clears it to (0, 0, 0, 0) or keeps what it holds.
fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    clear: bool,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("slices"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: if clear {
                    wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                } else {
                    wgpu::LoadOp::Load
                },
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Maps `slice` for reading once the queue's work is done, waits for it, and returns its
/// bytes; a failed map is [`GpuError::Readback`].
fn map_read<'a>(
    gpu: &Gpu,
    slice: &wgpu::BufferSlice<'a>,
) -> Result<wgpu::BufferView, GpuError> {
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| GpuError::Readback(e.to_string()))?
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    slice
        .get_mapped_range()
        .map_err(|e| GpuError::Readback(e.to_string()))
}

/// The bind group of `uniforms` and the views of the volume, the LUT, the 2-D stack and the
/// light buffer (bindings 1 to 4).
fn bind(
    gpu: &Gpu,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    [volume, lut, stack, light]: [&wgpu::TextureView; 4],
) -> wgpu::BindGroup {
    let view = |binding, v| wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::TextureView(v),
    };
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            view(1, volume),
            view(2, lut),
            view(3, stack),
            view(4, light),
        ],
    })
}

impl SliceRenderer<'_> {
    // ANCHOR: stack
    /// The bind group with the stack of 2-D slices along `axis`: a 2-D array texture whose
    /// layer k is data slice k, its texel (x, y) the node at the other two axes in
    /// increasing order — the three stacks 2-D texture slicing keeps, built on first use.
    fn stack(&self, axis: usize) -> &wgpu::BindGroup {
        self.stacks[axis].get_or_init(|| {
            let dims = self.grid.dims();
            let (r, u) = [(1, 2), (0, 2), (0, 1)][axis];
            let comps = if self.format == wgpu::TextureFormat::Rgba32Float {
                4
            } else {
                1
            };
            let mut layers = Vec::with_capacity(self.texels.len());
            for k in 0..dims[axis] {
                for y in 0..dims[u] {
                    for x in 0..dims[r] {
                        let mut node = [0; 3];
                        (node[axis], node[r], node[u]) = (k, x, y);
                        let i = self.grid.index(node[0], node[1], node[2]) * comps;
                        layers.extend_from_slice(&self.texels[i..i + comps]);
                    }
                }
            }
            let size = wgpu::Extent3d {
                width: dims[r] as u32,
                height: dims[u] as u32,
                depth_or_array_layers: dims[axis] as u32,
            };
            let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
            let tex = texture(
                self.gpu,
                size,
                wgpu::TextureDimension::D2,
                self.format,
                usage,
            );
            upload(
                self.gpu,
                &tex,
                bytemuck::cast_slice(&layers),
                4 * comps as u32,
            );
            let view = tex.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            });
            bind(
                self.gpu,
                &self.layout,
                &self.uniforms,
                [&self.volume_view, &self.lut_view, &view, &self.no_light],
            )
        })
    }
    // ANCHOR_END: stack
}

/// Uploads and renders once: [`SliceRenderer::new`] then [`SliceRenderer::render`].
pub fn render_slices(
    gpu: &Gpu,
    field: &ScalarField,
    lut: &Lut,
    camera: &Camera,
    settings: &SliceSettings,
) -> Result<(Image, u32), GpuError> {
    SliceRenderer::new(gpu, field, lut, settings.classification)?.render(camera, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every WGSL module parses and validates with naga; no device needed.
    #[test]
    fn shaders_validate() {
        let module =
            wgpu::naga::front::wgsl::parse_str(SLICING_WGSL).expect("slicing.wgsl parses");
        wgpu::naga::valid::Validator::new(
            wgpu::naga::valid::ValidationFlags::all(),
            wgpu::naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .expect("slicing.wgsl validates");
    }
}
