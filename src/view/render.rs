//! wgpu drawing of a [`scene::Mesh`](crate::view::scene::Mesh) into a texture.
//!
//! One [`Renderer::render`] that never touches a window surface: it draws into a
//! [`Target`] (colour + depth textures). The window shows that colour texture inside
//! an egui panel (registered as a native egui texture); the headless renderer copies it
//! back and writes PNG. So both show the same pixels from the same code.

use crate::view::scene::{Frame, Mesh, Vertex};
use anyhow::{Context, Result, anyhow};
use glam::{Mat4, Vec3};

/// Colour format of a [`Target`]: plain (non-sRGB) RGBA8 holding sRGB-encoded colours.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Depth format of a [`Target`].
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The scene shader (validated by naga in a test).
pub const SHADER: &str = include_str!("../../shaders/scene.wgsl");
/// Background colour (sRGB).
pub const BACKGROUND: [f64; 3] = [0.96, 0.965, 0.975];

/// An orbit camera: looks at `target` from `distance_m` away, at `azimuth_deg` about +Z
/// (0 looks from +X, downstream) and `elevation_deg` above the XY plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Azimuth (deg).
    pub azimuth_deg: f32,
    /// Elevation (deg).
    pub elevation_deg: f32,
    /// Distance from the target (m).
    pub distance_m: f32,
    /// The point looked at (m, scene frame).
    pub target_m: [f32; 3],
    /// Vertical field of view (deg).
    pub fov_deg: f32,
}

impl Camera {
    /// The default view (from ahead, left and above) fitted to `frame` in a picture
    /// of `aspect` (width / height): wing and wake fill it, centred, with room for the
    /// wing at every point of `sweep` (the space it sweeps over the run:
    /// [`Frame::swept_wing`]) and for the wake to reach `wake_length_m` behind the root
    /// leading edge (the length it will have at the end of the run).
    pub fn fit(frame: &Frame, sweep: &[[f32; 3]], wake_length_m: f32, aspect: f32) -> Self {
        let mut points: Vec<Vec3> = frame
            .wing_nodes
            .iter()
            .chain(&frame.wake_nodes)
            .chain(sweep)
            .filter(|v| v.iter().all(|x| x.is_finite()))
            .map(|v| Vec3::from(*v))
            .collect();
        if points.is_empty() {
            points = vec![Vec3::splat(-1.0), Vec3::splat(1.0)];
        }
        let (lo, hi) = points.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), p| (l.min(*p), h.max(*p)));
        if wake_length_m.is_finite() && wake_length_m > hi.x {
            // The wake still to come: its far end, over the wing's span.
            points.push(Vec3::new(wake_length_m, lo.y, 0.5 * (lo.z + hi.z)));
            points.push(Vec3::new(wake_length_m, hi.y, 0.5 * (lo.z + hi.z)));
        }
        let fov_deg: f32 = 35.0;
        let mut cam = Self {
            azimuth_deg: -140.0,
            elevation_deg: 28.0,
            distance_m: 1.0,
            target_m: (0.5 * (lo + hi)).into(),
            fov_deg,
        };
        // The points' extent across the view (right, up) and along it: centre the
        // target on it and step back until the picture holds it with a margin.
        let eye_dir = (cam.eye() - Vec3::from(cam.target_m)).normalize();
        let right = Vec3::Z.cross(eye_dir).normalize_or_zero();
        let up = eye_dir.cross(right);
        let centre = Vec3::from(cam.target_m);
        let (mut u, mut v, mut w) = ([f32::INFINITY, f32::NEG_INFINITY], [f32::INFINITY, f32::NEG_INFINITY], 0.0f32);
        for p in &points {
            let d = *p - centre;
            let (pu, pv) = (d.dot(right), d.dot(up));
            u = [u[0].min(pu), u[1].max(pu)];
            v = [v[0].min(pv), v[1].max(pv)];
            w = w.max(d.dot(eye_dir));
        }
        let target = centre + right * (0.5 * (u[0] + u[1])) + up * (0.5 * (v[0] + v[1]));
        let half_u = (0.5 * (u[1] - u[0])).max(0.5 * frame.chord_m);
        let half_v = (0.5 * (v[1] - v[0])).max(0.5 * frame.chord_m);
        let tan = (0.5 * fov_deg.to_radians()).tan();
        // 0.8: a margin; the nearest points (w in front of the target) look larger.
        let distance = (half_v / (0.8 * tan)).max(half_u / (0.8 * tan * aspect.max(0.1))) + w;
        cam.target_m = target.into();
        cam.distance_m = if distance.is_finite() && distance > 0.0 { distance } else { 10.0 };
        cam
    }

    /// Eye position (m).
    pub fn eye(&self) -> Vec3 {
        let (az, el) = (self.azimuth_deg.to_radians(), self.elevation_deg.to_radians());
        Vec3::from(self.target_m) + self.distance_m * Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    }

    /// World to clip (wgpu's depth range 0..1), Z up.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let view = glam::camera::rh::view::look_at_mat4(self.eye(), Vec3::from(self.target_m), Vec3::Z);
        let near = (self.distance_m * 0.01).max(1e-4);
        let far = self.distance_m * 50.0 + 1.0;
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_deg.to_radians(), aspect.max(1e-3), near, far);
        proj * view
    }

    /// Orbit by a pointer drag (pixels).
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.azimuth_deg = (self.azimuth_deg - 0.4 * dx).rem_euclid(360.0);
        self.elevation_deg = (self.elevation_deg + 0.4 * dy).clamp(-89.0, 89.0);
    }

    /// Pan by a pointer drag (pixels, `height` the viewport height in pixels).
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let per_px = 2.0 * self.distance_m * (0.5 * self.fov_deg.to_radians()).tan() / height.max(1.0);
        let fwd = (Vec3::from(self.target_m) - self.eye()).normalize_or_zero();
        let right = fwd.cross(Vec3::Z).normalize_or_zero();
        let up = right.cross(fwd);
        let t = Vec3::from(self.target_m) - right * dx * per_px + up * dy * per_px;
        self.target_m = t.into();
    }

    /// Zoom by a factor (> 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m / factor).clamp(1e-3, 1e5);
        }
    }
}

/// Colour + depth textures drawn into.
#[derive(Debug)]
pub struct Target {
    /// Pixels (width, height).
    pub size: (u32, u32),
    /// The colour texture ([`COLOR_FORMAT`]).
    pub color: wgpu::Texture,
    /// Its view.
    pub color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

impl Target {
    /// New textures of `size` (clamped to at least 1x1).
    pub fn new(device: &wgpu::Device, size: (u32, u32)) -> Self {
        let size = (size.0.max(1), size.1.max(1));
        let extent = wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 };
        let color = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("flapwing colour"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("flapwing depth"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let color_view = color.create_view(&wgpu::TextureViewDescriptor::default());
        let depth_view = depth.create_view(&wgpu::TextureViewDescriptor::default());
        Self { size, color, color_view, depth_view }
    }

    /// Copy the colour texture back (blocking) as RGBA8 rows.
    pub fn read_rgba(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<image::RgbaImage> {
        let (w, h) = self.size;
        let row = 4 * w;
        let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("flapwing readback"),
            size: u64::from(padded) * u64::from(h),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
        enc.copy_texture_to_buffer(
            self.color.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded), rows_per_image: Some(h) },
            },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        );
        queue.submit([enc.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| anyhow!("GPU readback failed: {e}"))?;
        rx.recv().context("GPU readback: no answer")?.map_err(|e| anyhow!("GPU readback failed: {e}"))?;
        let data = slice.get_mapped_range().map_err(|e| anyhow!("GPU readback failed: {e}"))?;
        let mut pixels = Vec::with_capacity((row * h) as usize);
        for r in 0..h as usize {
            let start = r * padded as usize;
            pixels.extend_from_slice(&data[start..start + row as usize]);
        }
        drop(data);
        buffer.unmap();
        image::RgbaImage::from_raw(w, h, pixels).context("readback: wrong pixel count")
    }
}

/// A growable vertex buffer.
#[derive(Debug, Default)]
struct Vertices {
    buffer: Option<wgpu::Buffer>,
    capacity: usize,
    count: u32,
}

impl Vertices {
    fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[Vertex]) {
        self.count = data.len() as u32;
        if data.is_empty() {
            return;
        }
        if self.buffer.is_none() || self.capacity < data.len() {
            let capacity = data.len().next_power_of_two();
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("flapwing vertices"),
                size: (capacity * std::mem::size_of::<Vertex>()) as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.capacity = capacity;
        }
        if let Some(b) = &self.buffer {
            queue.write_buffer(b, 0, bytemuck::cast_slice(data));
        }
    }
}

/// Pipelines and buffers of the scene.
#[derive(Debug)]
pub struct Renderer {
    triangles: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    sheet: wgpu::RenderPipeline,
    filaments: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    tri: Vertices,
    line: Vertices,
    sheet_v: Vertices,
    filament_v: Vertices,
}

impl Renderer {
    /// Compile the shader and build the pipelines on `device`.
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("flapwing uniforms"),
            size: 80,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("flapwing uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("flapwing uniforms"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("flapwing"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
        // Translucent: blended over what is drawn (the alpha channel stays 1), tested
        // against the opaque depth but not writing it.
        let blend =
            wgpu::BlendState { color: wgpu::BlendState::ALPHA_BLENDING.color, alpha: wgpu::BlendComponent::OVER };
        let make = |topology: wgpu::PrimitiveTopology, label: &str, translucent: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState { topology, cull_mode: None, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(!translucent),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: translucent.then_some(blend),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let triangles = make(wgpu::PrimitiveTopology::TriangleList, "flapwing triangles", false);
        let lines = make(wgpu::PrimitiveTopology::LineList, "flapwing lines", false);
        let sheet = make(wgpu::PrimitiveTopology::TriangleList, "flapwing sheet", true);
        let filaments = make(wgpu::PrimitiveTopology::LineList, "flapwing filaments", true);
        Self {
            triangles,
            lines,
            sheet,
            filaments,
            uniforms,
            bind_group,
            tri: Vertices::default(),
            line: Vertices::default(),
            sheet_v: Vertices::default(),
            filament_v: Vertices::default(),
        }
    }

    /// Upload a mesh (replaces the last one).
    pub fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, mesh: &Mesh) {
        self.tri.upload(device, queue, &mesh.triangles);
        self.line.upload(device, queue, &mesh.lines);
        self.sheet_v.upload(device, queue, &mesh.sheet);
        self.filament_v.upload(device, queue, &mesh.filaments);
    }

    /// Draw the uploaded mesh into `target` as seen by `camera` (records into `encoder`).
    pub fn render(&self, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder, target: &Target, camera: &Camera) {
        let aspect = target.size.0 as f32 / target.size.1 as f32;
        let vp = camera.view_proj(aspect).to_cols_array();
        let light = (Vec3::new(-0.3, -0.5, 1.0).normalize()
            + 0.3 * (camera.eye() - Vec3::from(camera.target_m)).normalize())
        .normalize();
        let mut u = [0.0f32; 20];
        u[..16].copy_from_slice(&vp);
        u[16..19].copy_from_slice(&light.to_array());
        queue.write_buffer(&self.uniforms, 0, bytemuck::cast_slice(&u));
        let [r, g, b] = BACKGROUND;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("flapwing scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.bind_group, &[]);
        // Opaque first, then the translucent ones over them.
        for (pipeline, v) in [
            (&self.triangles, &self.tri),
            (&self.lines, &self.line),
            (&self.sheet, &self.sheet_v),
            (&self.filaments, &self.filament_v),
        ] {
            if let (Some(buf), true) = (&v.buffer, v.count > 0) {
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, buf.slice(..));
                pass.draw(0..v.count, 0..1);
            }
        }
    }
}

/// A device for offscreen rendering: any adapter there is, software ones first
/// (`WGPU_BACKEND` narrows the backends, e.g. `vulkan` or `gl`).
pub fn headless_device() -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo)> {
    let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    let backends = desc.backends;
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
    adapters.sort_by_key(|a| match a.get_info().device_type {
        wgpu::DeviceType::Cpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::DiscreteGpu => 2,
        _ => 3,
    });
    let Some(adapter) = adapters.into_iter().next() else {
        if let Ok(named) = std::env::var("WGPU_BACKEND")
            && !named.trim().is_empty()
            && backends.is_empty()
        {
            return Err(anyhow!(
                "WGPU_BACKEND={named:?} names no graphics backend: use vulkan, gl, metal or dx12 (or a \
                 comma-separated list of them), or leave it unset"
            ));
        }
        return Err(anyhow!(
            "no graphics adapter found (backends {backends:?}): install the Debian package \
             `mesa-vulkan-drivers` (lavapipe, software Vulkan) or `libegl-mesa0` (llvmpipe over EGL)"
        ));
    };
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("flapwing headless"),
        required_limits: wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
        ..Default::default()
    }))
    .with_context(|| format!("cannot open a device on the adapter {} ({:?})", info.name, info.backend))?;
    Ok((device, queue, info))
}
