// The viewer's blit: copies the scene image that ivg_render drew offscreen
// into egui's render pass, inside the viewport rectangle egui sets for the
// paint callback. The image is already display-encoded (the renderer's
// tone-map pass wrote it for a target of the same sRGB-ness as egui's), so
// texels pass through unchanged. One triangle covers the viewport.

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@group(0) @binding(0) var scene_image: texture_2d<f32>;
@group(0) @binding(1) var scene_sampler: sampler;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // (0,0), (2,0), (0,2) in uv: a triangle whose inside covers [0,1]².
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    var out: VertexOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSample(scene_image, scene_sampler, in.uv).rgb, 1.0);
}
