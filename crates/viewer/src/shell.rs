//! The window: [`Shell`] is the winit application around the app
//! ([`Viewer`]): one window, `egui_winit` for input, `egui_wgpu`'s winit
//! painter for the surface, device and queue (which the scene renderer
//! shares). It is what eframe would provide; eframe itself is not used (see
//! Cargo.toml). Each redraw runs one frame of the app (`app`) and, in a
//! `--screenshot` run, asks it whether to go on.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use egui::ViewportId;
use winit::application::ApplicationHandler;
use winit::event::{StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

use crate::ViewerArgs;
use crate::app::Step;
use crate::state::Viewer;

/// Runs the viewer (see [`crate::run`]).
pub fn run(args: ViewerArgs) -> anyhow::Result<()> {
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow!("cannot open a window: {e} (is an X server running and DISPLAY set?)")
    })?;
    let mut shell = Shell::new(args, &event_loop)?;
    event_loop
        .run_app(&mut shell)
        .map_err(|e| anyhow!("the window's event loop failed: {e}"))?;
    shell.viewer.save_settings();
    shell.outcome
}

/// The winit application around [`Viewer`].
pub struct Shell {
    ctx: egui::Context,
    painter: egui_wgpu::winit::Painter,
    window: Option<Arc<Window>>,
    input: Option<egui_winit::State>,
    viewer: Viewer,
    outcome: anyhow::Result<()>,
}

impl Shell {
    fn new(args: ViewerArgs, event_loop: &EventLoop<()>) -> anyhow::Result<Shell> {
        let ctx = egui::Context::default();
        let config = egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::from_display_handle(
                event_loop.owned_display_handle(),
            ),
            ..Default::default()
        };
        let painter = pollster::block_on(egui_wgpu::winit::Painter::new(
            ctx.clone(),
            config,
            false,
            egui_wgpu::RendererOptions::default(),
        ));
        Ok(Shell {
            ctx,
            painter,
            window: None,
            input: None,
            viewer: Viewer::new(args),
            outcome: Ok(()),
        })
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        self.outcome = Err(error);
        event_loop.exit();
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let (Some(window), Some(input)) = (self.window.clone(), self.input.as_mut()) else {
            return;
        };
        let Some(render_state) = self.painter.render_state() else {
            return;
        };
        let raw = input.take_egui_input(&window);
        let output = self
            .ctx
            .run_ui(raw, |ui| self.viewer.frame(ui, &render_state));
        input.handle_platform_output(&window, output.platform_output);
        let ppp = output.pixels_per_point;
        let primitives = self.ctx.tessellate(output.shapes, ppp);
        let mut textures = output.textures_delta;
        self.painter.paint_and_update_textures(
            ViewportId::ROOT,
            ppp,
            [0.08, 0.08, 0.09, 1.0],
            &primitives,
            &mut textures,
            Vec::new(),
            &window,
        );
        if let Some(title) = self.viewer.title_change() {
            window.set_title(&title);
        }
        match self.viewer.screenshot_step(&render_state) {
            Step::Continue => {}
            Step::Done => event_loop.exit(),
            Step::Failed(e) => self.fail(event_loop, e),
        }
        let delay = output
            .viewport_output
            .get(&ViewportId::ROOT)
            .map_or(Duration::MAX, |v| v.repaint_delay);
        if delay.is_zero() {
            window.request_redraw();
        } else if let Some(at) = Instant::now().checked_add(delay) {
            event_loop.set_control_flow(ControlFlow::WaitUntil(at));
        } else {
            event_loop.set_control_flow(ControlFlow::Wait);
        }
    }
}

impl ApplicationHandler for Shell {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let attributes = Window::default_attributes()
            .with_title("ivg")
            .with_inner_size(winit::dpi::LogicalSize::new(1280.0, 800.0));
        let window = match event_loop.create_window(attributes) {
            Ok(w) => Arc::new(w),
            Err(e) => return self.fail(event_loop, anyhow!("cannot create the window: {e}")),
        };
        if let Err(e) = pollster::block_on(
            self.painter
                .set_window(ViewportId::ROOT, Some(window.clone())),
        ) {
            return self.fail(event_loop, anyhow!("no GPU for the window: {e}"));
        }
        self.input = Some(egui_winit::State::new(
            self.ctx.clone(),
            ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            window.theme(),
            self.painter.max_texture_side(),
        ));
        window.request_redraw();
        self.window = Some(window);
    }

    fn new_events(&mut self, _event_loop: &ActiveEventLoop, cause: StartCause) {
        if let (StartCause::ResumeTimeReached { .. }, Some(w)) = (cause, &self.window) {
            w.request_redraw();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(window) = self.window.clone() else {
            return;
        };
        if let Some(input) = self.input.as_mut() {
            let response = input.on_window_event(&window, &event);
            if response.repaint {
                window.request_redraw();
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let (Some(w), Some(h)) = (
                    std::num::NonZeroU32::new(size.width),
                    std::num::NonZeroU32::new(size.height),
                ) {
                    self.painter.on_window_resized(ViewportId::ROOT, w, h);
                }
                window.request_redraw();
            }
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            _ => {}
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.painter.destroy();
    }
}
