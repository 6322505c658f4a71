//! The wgpu renderer shared by the viewer, headless renders, image tests and
//! benchmarks.
//!
//! Built so far: direct light per frame from point, spot and directional
//! lights (glTF `KHR_lights_punctual` units and falloff, the formulas of
//! [`ivg_scene::light`] mirrored in `shaders/direct.wgsl`), shadow maps with
//! PCF ([`shadow`]), base colour and emission textures and tangent-space
//! normal maps (`material`), and one display transform — exposure, tone
//! map, sRGB — for every target ([`tonemap`]), and indirect light from the
//! baked irradiance-vector grids ([`grid`], attached with
//! [`Renderer::set_grids`]), and normal detail from each object's APO or
//! atlas ([`detail_pass`], attached with [`Renderer::set_detail`], drawn
//! when [`RenderOptions::detail`] asks for it), and indirect light per
//! vertex from surface bakes (`surface`, attached with
//! [`Renderer::set_surfaces`]) instead of a grid. The renderer takes
//! structures, not files: grid and detail folders are read by their
//! owners, [`ivg_grid::read_grid_folder`], [`ivg_grid::read_surface_folder`]
//! and [`ivg_apo::read_detail_folder`].
//!
//! A frame is: the shadow pass (only when a light casts a shadow and the
//! lights changed), the direct pass into an `Rgba16Float` HDR target, and the
//! tone-map pass into the caller's view. Pipelines are variants of the WGSL
//! files created on first use (override constants), and
//! [`Renderer::report`] lists the passes and variants a scene used.
//!
//! ```
//! use glam::Vec3;
//! use ivg_render::{GpuContext, RenderError, RenderOptions, Renderer, RendererSettings};
//! use ivg_scene::{Camera, Light, Object, Scene, shapes::quad};
//!
//! let Ok(gpu) = GpuContext::headless() else { return Ok(()) }; // no GPU and no lavapipe here
//! let mut scene = Scene { materials: vec![Default::default()], ..Scene::default() };
//! scene.objects.push(Object::new(quad("floor", 2.0, 2.0)));
//! scene.lights.push(Light::point("bulb", Vec3::new(0.0, 1.0, 0.0), Vec3::ONE, 2.0));
//! let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.01), Vec3::ZERO, Vec3::Y, 1.0);
//! let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
//! let image = renderer.capture_srgb(&camera, &RenderOptions::default(), 32, 32)?;
//! assert!(image.get_pixel(16, 16)[0] > 0);
//! # let _: Option<RenderError> = None;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bump;
pub mod capture;
pub mod detail;
pub mod detail_pass;
pub mod direct;
pub mod error;
pub mod gpu;
mod gpu_timer;
pub mod grid;
pub mod interface;
mod material;
mod mesh;
pub mod renderer;
pub mod shadow;
mod sky;
mod surface;
pub mod timing;
pub mod tonemap;
#[cfg(test)]
mod wgsl_layout;

pub use capture::{DEFAULT_CAPTURE_SIZE, DEFAULT_TILE};
pub use detail_pass::{DetailMode, GeometryMode};
pub use error::{RenderError, Result};
pub use gpu::GpuContext;
pub use ivg_measure::LinearImage;
pub use renderer::{
    FrameTile, LightMode, RenderOptions, RenderReport, RenderTarget, Renderer, RendererSettings,
};
pub use shadow::ShadowSettings;
pub use tonemap::ToneMap;
