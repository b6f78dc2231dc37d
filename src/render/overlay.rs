//! egui drawn over a frame: the colormap legend (in `render` images and
//! the viewer) and the viewer's panels. One code path for both, so the
//! legend a PNG shows is the one the window shows.

use super::{ColorBy, Style};
use crate::gpu::GpuContext;

/// An egui context and its wgpu renderer, for one colour format.
pub struct Overlay {
    pub egui: egui::Context,
    renderer: egui_wgpu::Renderer,
    warmed_up: bool,
}

impl Overlay {
    pub fn new(ctx: &GpuContext, format: wgpu::TextureFormat) -> Self {
        Overlay {
            egui: egui::Context::default(),
            renderer: egui_wgpu::Renderer::new(&ctx.device, format, Default::default()),
            warmed_up: false,
        }
    }

    /// Input for a frame without a window: just the screen size.
    pub fn headless_input(size: (u32, u32), pixels_per_point: f32) -> egui::RawInput {
        egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(size.0 as f32, size.1 as f32) / pixels_per_point,
            )),
            ..Default::default()
        }
    }

    /// Runs `ui` on `input` and records drawing its output over `view`
    /// (loaded, not cleared). egui blends in gamma space, so `view` should
    /// be a non-sRGB view of the target (see [`OffscreenTarget::views`]).
    ///
    /// [`OffscreenTarget::views`]: super::OffscreenTarget::views Returns what egui asks of the platform
    /// (cursor, clipboard), for a window to apply.
    pub fn draw(
        &mut self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        size: (u32, u32),
        input: egui::RawInput,
        mut ui: impl FnMut(&egui::Context),
    ) -> egui::PlatformOutput {
        let mut output = self.egui.run_pass(input.clone(), |c| ui(c));
        if !self.warmed_up {
            // egui lays new areas out invisibly in their first pass and
            // shows them from the second: a one-off image would have none.
            let first = output.textures_delta;
            output = self.egui.run_pass(input, |c| ui(c));
            let mut delta = first;
            delta.append(std::mem::take(&mut output.textures_delta));
            output.textures_delta = delta;
            self.warmed_up = true;
        }
        let ppp = output.pixels_per_point;
        let jobs = self
            .egui
            .tessellate(std::mem::take(&mut output.shapes), ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.0, size.1],
            pixels_per_point: ppp,
        };
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                self.renderer
                    .update_texture(&ctx.device, &ctx.queue, *id, delta);
            }
        }
        let extra = self
            .renderer
            .update_buffers(&ctx.device, &ctx.queue, encoder, &jobs, &screen);
        if !extra.is_empty() {
            ctx.queue.submit(extra);
        }
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("overlay"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.renderer
                .render(&mut pass.forget_lifetime(), &jobs, &screen);
        }
        for id in &output.textures_delta.free {
            self.renderer.free_texture(id);
        }
        output.textures_delta.clear();
        output.platform_output
    }
}

/// The colormap legend, bottom left: title, colour bar, range. Nothing for
/// styles that use no colormap; a two-swatch key for the highlight mode.
pub fn legend(c: &egui::Context, style: &Style) {
    legend_titled(c, style, style.color_by.label());
}

/// [`legend`] with its own title (a file attribute's name, say).
pub fn legend_titled(c: &egui::Context, style: &Style, title: &str) {
    if style.color_by == ColorBy::Own {
        return;
    }
    egui::Area::new(egui::Id::unique("jostle legend"))
        .anchor(egui::Align2::LEFT_BOTTOM, egui::vec2(10.0, -10.0))
        .fade_in(false)
        .interactable(false)
        .show(c, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.label(egui::RichText::new(title).strong());
                if style.color_by == ColorBy::Collided {
                    let [r, g, b] = style
                        .highlight
                        .to_array()
                        .map(|x| (super::linear_to_srgb(x) * 255.0) as u8);
                    swatch(ui, egui::Color32::from_rgb(r, g, b), "collided this step");
                    swatch(ui, egui::Color32::from_gray(150), "not collided");
                    return;
                }
                let (w, h) = (180.0, 14.0);
                let (rect, _) = ui.allocate_exact_size(egui::vec2(w, h), egui::Sense::hover());
                let steps = 64;
                for i in 0..steps {
                    let t = (i as f32 + 0.5) / steps as f32;
                    let [r, g, b] = style.colormap.srgb(t);
                    let x0 = rect.left() + w * i as f32 / steps as f32;
                    let cell = egui::Rect::from_min_max(
                        egui::pos2(x0, rect.top()),
                        egui::pos2(x0 + w / steps as f32 + 0.5, rect.bottom()),
                    );
                    ui.painter()
                        .rect_filled(cell, 0.0, egui::Color32::from_rgb(r, g, b));
                }
                ui.horizontal(|ui| {
                    ui.set_width(w);
                    ui.label(format!("{:.3}", style.range.0));
                    ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                        ui.label(format!("{:.3}", style.range.1));
                    });
                });
            });
        });
}

fn swatch(ui: &mut egui::Ui, colour: egui::Color32, text: &str) {
    ui.horizontal(|ui| {
        let (rect, _) = ui.allocate_exact_size(egui::vec2(14.0, 14.0), egui::Sense::hover());
        ui.painter().rect_filled(rect, 2.0, colour);
        ui.label(text);
    });
}
