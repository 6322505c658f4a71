// The grid lookup's compute twin: grid_irradiance of grid.wgsl (prepended,
// with basis.wgsl: ivg_render::shaders::GRID_EVAL) at one query (point,
// normal) per invocation, so that tests compare the shader with its CPU twin
// grid::CpuGrid (ivg_render::grid::reconstruct_gpu). Kept out of grid.wgsl so
// that the direct pass does not carry it.

struct GridQuery {
    point: vec4<f32>,
    normal: vec4<f32>,
}

@group(3) @binding(3) var<storage, read> grid_queries: array<GridQuery>;
@group(3) @binding(4) var<storage, read_write> grid_results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_grid_reconstruct(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&grid_results) {
        return;
    }
    let q = grid_queries[i];
    grid_results[i] = vec4<f32>(grid_irradiance(q.point.xyz, q.normal.xyz), 1.0);
}
