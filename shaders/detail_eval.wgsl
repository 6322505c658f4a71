// The detail evaluator: the APO and atlas lookups of apo.wgsl and atlas.wgsl
// (prepended, ivg_render::shaders::DETAIL_EVAL) run over a list of query
// points on the GPU, so that tests and benchmarks compare the shader's
// lookups with their CPU twins texel for texel (ivg_render::detail::evaluate_apo,
// evaluate_atlas). Groups 0 and 1: the APO and the atlas queries (read-only
// storage) and their results; group 3: the detail structures (apo.wgsl, atlas.wgsl).
struct EvalApoQuery { position: vec3<f32>, pad0: f32, normal: vec3<f32>, pad1: f32 }
struct EvalApoResult { normal: vec3<f32>, word: u32 }
struct EvalAtlasQuery { bary: vec3<f32>, triangle: u32 }

@group(0) @binding(0) var<storage, read> apo_queries: array<EvalApoQuery>;
@group(0) @binding(1) var<storage, read_write> apo_results: array<EvalApoResult>;
@group(1) @binding(0) var<storage, read> atlas_queries: array<EvalAtlasQuery>;
@group(1) @binding(1) var<storage, read_write> atlas_results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn eval_apo(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&apo_queries) {
        return;
    }
    let q = apo_queries[i];
    apo_results[i] = EvalApoResult(apo_lookup(q.position, q.normal), apo_lookup_word(q.position));
}

@compute @workgroup_size(64)
fn eval_atlas(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&atlas_queries) {
        return;
    }
    let q = atlas_queries[i];
    atlas_results[i] = vec4<f32>(atlas_lookup(q.triangle, q.bary), 0.0);
}
