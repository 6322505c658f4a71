// Shadow-map depth pass: one light view (a cube face, a spot, a fitted
// directional box) per render pass, depth only. The view matrix comes through
// a dynamic uniform offset; biases are in the pipeline (shadow.rs) and in the
// receiver's normal offset (direct.wgsl).

// GpuShadowView v1 (crates/render/src/shadow.rs), 256-byte aligned.
struct ShadowView {
    view_proj: mat4x4<f32>,
}

// GpuObject v1 (crates/render/src/mesh.rs).
struct Object {
    origin: vec4<f32>,
}

@group(0) @binding(0) var<uniform> view: ShadowView;
@group(1) @binding(0) var<uniform> object: Object;

@vertex
fn vs_main(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return view.view_proj * vec4<f32>(position + object.origin.xyz, 1.0);
}
