"""GLSL for ray/tet exit projected tetrahedra, built with GPUShaderCreateInfo.

Each tet's four faces are rasterised with back faces culled, so every covered pixel gets one
fragment at the ray's entry point. The fragment shader fetches the tet's planes and affine
fields by the flat tet index, finds the exit point, looks the segment up in the
pre-integration tables (manual trilinear texelFetch: exact float weights, no dependency on
the sampler state) and shades it with the paper's steps 1-8.

Modes (``P.mode.x``): 0 composite, 1 depth peel (write the farthest depth strictly in front
of the previous layer into an R32F target), 2 composite only the fragment of the current
layer (used for cyclic groups, see renderer.py).

The shader is created on first use, never at import time (background mode has no GPU).
"""
from __future__ import annotations

_SHADER = None

TYPEDEFS = """
struct TetParams {
  mat4 mvp;
  vec4 eye;       /* xyz: eye (w = 1) or view direction (w = 0), in shifted object space */
  vec4 light;     /* xyz: unit vector towards the light (object space); w = 1: headlight */
  vec4 weights;   /* ambient, diffuse, specular s, exponent p */
  vec4 extra;     /* fixed w (< 0: pre-integrated), ref_length, depth epsilon, 0 */
  vec4 srange;    /* scalar lo, 1 / (hi - lo), projection [2][2], [2][3] (orthographic clip) */
  ivec4 dims;     /* table sizes: n_sf, n_sb, n_l, data texture width */
  ivec4 mode;     /* x: 0 composite, 1 depth peel, 2 composite current layer;
                     y: opaque depth clip 0 off, 1 perspective, 2 orthographic */
  vec4 to_world0; /* rows of the linear part of object -> world: segment lengths are world */
  vec4 to_world1;
  vec4 to_world2;
};
"""

# Vertex pulling: vertex k draws corner TRI[k % 12] of tet order[k / 12] (packing.TET_TRIANGLES).
VERTEX = """
ivec2 texel_of(int i)
{
  return ivec2(i % P.dims.w, i / P.dims.w);
}

void main()
{
  const int TRI[12] = int[12](1, 2, 3, 0, 3, 2, 0, 1, 3, 0, 2, 1);
  int slot = gl_VertexID / 12;
  int corner = TRI[gl_VertexID % 12];
  int t = int(texelFetch(order_tex, texel_of(slot), 0).r);
  ivec4 vid = ivec4(texelFetch(tet_verts, texel_of(t), 0));
  int v = corner == 0 ? vid.x : (corner == 1 ? vid.y : (corner == 2 ? vid.z : vid.w));
  vec3 pos = texelFetch(points_tex, texel_of(v), 0).xyz;
  obj_pos = pos;
  tet_id = t;
  gl_Position = P.mvp * vec4(pos, 1.0);
}
"""

FRAGMENT = """
vec4 tet_texel(int t, int k)
{
  int i = t * 8 + k;
  int w = P.dims.w;
  return texelFetch(tet_data, ivec2(i % w, i / w), 0);
}

/* Table values at continuous texel coordinates c in [0, n-1]: trilinear, written out with
   texelFetch so the weights are exact floats (hardware filtering uses 8-bit weights). The
   diffuse/specular tables are only read when lighting needs them. */
void table_fetch(vec3 c, bool lit, out vec4 a, out vec4 b, out vec4 d)
{
  ivec3 hi = P.dims.xyz - 1;
  vec3 cc = clamp(c, vec3(0.0), vec3(hi));
  ivec3 i0 = min(ivec3(floor(cc)), max(hi - 1, ivec3(0)));
  vec3 f = cc - vec3(i0);
  ivec3 i1 = min(i0 + 1, hi);
  a = vec4(0.0); b = vec4(0.0); d = vec4(0.0);
  for (int k = 0; k < 8; k++) {
    ivec3 sel = ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    ivec3 ii = ivec3(sel.x == 1 ? i1.x : i0.x, sel.y == 1 ? i1.y : i0.y, sel.z == 1 ? i1.z : i0.z);
    vec3 ww = mix(vec3(1.0) - f, f, vec3(sel));
    float wk = ww.x * ww.y * ww.z;
    a += wk * texelFetch(table0, ii, 0);
    if (lit) {
      b += wk * texelFetch(table1, ii, 0);
      d += wk * texelFetch(table2, ii, 0);
    }
  }
}

SHADE_FUNCTION

/* View-axis depth (distance from the camera plane) of a point in shifted object space: the
   clip w for a perspective projection, from the clip z for an orthographic one. */
float view_depth(vec3 x)
{
  vec4 c = P.mvp * vec4(x, 1.0);
  return P.mode.y == 1 ? c.w : (P.srange.w - c.z) / P.srange.z;
}

void main()
{
  float clip_d = 3.0e38;
  if (P.mode.y != 0) {
    /* an opaque surface ends the ray: nothing of a tet entered behind it */
    clip_d = texelFetch(clip_depth, ivec2(gl_FragCoord.xy), 0).r;
    if (view_depth(obj_pos) >= clip_d) {
      discard;
    }
  }
  if (P.mode.x != 0) {
    float prev = texelFetch(layer_depth, ivec2(gl_FragCoord.xy), 0).r;
    if (P.mode.x == 1 && gl_FragCoord.z >= prev - P.extra.z) {
      discard;
    }
    if (P.mode.x == 2 && gl_FragCoord.z != prev) {
      discard;
    }
  }
  if (P.mode.x == 1) {
    out_color = vec4(gl_FragCoord.z, 0.0, 0.0, 1.0);
    return;
  }
  /* 1) entry point, exit point, segment length, scalars and gradients */
  vec3 p = obj_pos;
  vec3 dir = P.eye.w > 0.5 ? normalize(p - P.eye.xyz) : normalize(P.eye.xyz);
  float t_exit = 3.0e38;
  for (int k = 0; k < 4; k++) {
    vec4 pl = tet_texel(tet_id, k);
    float dn = dot(pl.xyz, dir);
    if (dn > 1e-12) {
      t_exit = min(t_exit, (pl.w - dot(pl.xyz, p)) / dn);
    }
  }
  if (t_exit > 1.0e38) {
    discard;
  }
  float t_len = max(t_exit, 0.0);
  vec3 q = p + t_len * dir;
  if (P.mode.y != 0) {
    /* the segment ends at the surface (view depth is affine along the ray) */
    float dp = view_depth(p), dq = view_depth(q);
    if (dq > clip_d) {
      q = p + (q - p) * clamp((clip_d - dp) / (dq - dp), 0.0, 1.0);
    }
  }
  vec3 seg = q - p;
  float len = length(vec3(dot(P.to_world0.xyz, seg), dot(P.to_world1.xyz, seg), dot(P.to_world2.xyz, seg)));
  vec4 sc = tet_texel(tet_id, 4);
  float s_f = dot(sc.xyz, p) + sc.w;
  float s_b = dot(sc.xyz, q) + sc.w;
  vec4 r0 = tet_texel(tet_id, 5), r1 = tet_texel(tet_id, 6), r2 = tet_texel(tet_id, 7);
  vec3 g_f = vec3(dot(r0.xyz, p) + r0.w, dot(r1.xyz, p) + r1.w, dot(r2.xyz, p) + r2.w);
  vec3 g_b = vec3(dot(r0.xyz, q) + r0.w, dot(r1.xyz, q) + r1.w, dot(r2.xyz, q) + r2.w);
  vec3 L = P.light.w > 0.5 ? -dir : P.light.xyz;
  out_color = shade(s_f, s_b, len, g_f, g_b, L);
}
"""

# Steps 2-8 of the paper; mirrors core.lighting.shade_segment (table layout in
# core.preintegrate: tex0 = (A, tau), tex1 = (F, sf), tex2 = (B, sb)).
SHADE = """
vec4 shade(float s_f, float s_b, float len, vec3 g_f, vec3 g_b, vec3 L)
{
  /* 2) l' = 1 - 2^-(l / ref_length) */
  float lp = 1.0 - exp2(-len / P.extra.y);
  /* 3) look up the three tables at (s_f, s_b, l'), endpoint-inclusive sampling */
  vec3 c = vec3(clamp((s_f - P.srange.x) * P.srange.y, 0.0, 1.0) * float(P.dims.x - 1),
                clamp((s_b - P.srange.x) * P.srange.y, 0.0, 1.0) * float(P.dims.y - 1),
                lp * float(P.dims.z - 1));
  vec4 t0, t1, t2;
  table_fetch(c, P.weights.y > 0.0 || P.weights.z > 0.0, t0, t1, t2);
  /* 4) diffuse intensity of the front and back gradient */
  float i_f = dot(g_f, L);
  float i_b = dot(g_b, L);
  /* 5) 6) specular: strength and front weight from the table, G_spec.L is linear */
  float s = t1.w + t2.w;
  float w = P.extra.x >= 0.0 ? P.extra.x : (s > 1e-12 ? t1.w / s : 0.5);
  float i_spec = P.weights.z > 0.0 ? s * pow(abs(w * i_f + (1.0 - w) * i_b), P.weights.w) : 0.0;
  /* 7) opacity from optical density */
  float alpha = 1.0 - exp(-t0.w);
  /* 8) sum of the colours (premultiplied, white specular) */
  vec3 rgb = P.weights.x * t0.rgb + P.weights.y * (abs(i_f) * t1.rgb + abs(i_b) * t2.rgb)
           + vec3(P.weights.z * i_spec);
  return vec4(rgb, alpha);
}
"""


def get_shader():
    """The projected-tetrahedra shader, compiled once on first use."""
    global _SHADER
    if _SHADER is None:
        import gpu

        iface = gpu.types.GPUStageInterfaceInfo("tet_iface")
        iface.smooth("VEC3", "obj_pos")
        iface.flat("INT", "tet_id")
        info = gpu.types.GPUShaderCreateInfo()
        info.typedef_source(TYPEDEFS)
        info.uniform_buf(0, "TetParams", "P")
        info.sampler(0, "FLOAT_2D", "tet_data")
        info.sampler(1, "FLOAT_3D", "table0")
        info.sampler(2, "FLOAT_3D", "table1")
        info.sampler(3, "FLOAT_3D", "table2")
        info.sampler(4, "FLOAT_2D", "layer_depth")
        info.sampler(5, "FLOAT_2D", "order_tex")
        info.sampler(6, "FLOAT_2D", "tet_verts")
        info.sampler(7, "FLOAT_2D", "points_tex")
        info.sampler(8, "FLOAT_2D", "clip_depth")
        info.vertex_in(0, "VEC4", "unused")
        info.vertex_out(iface)
        info.fragment_out(0, "VEC4", "out_color")
        info.vertex_source(VERTEX)
        info.fragment_source(FRAGMENT.replace("SHADE_FUNCTION", SHADE))
        _SHADER = gpu.shader.create_from_info(info)
    return _SHADER


def params_block(mvp, eye, light, weights, extra, srange, dims, mode, to_world) -> bytes:
    """std140 bytes of TetParams (column-major mat4); to_world: 3x3 linear part."""
    import numpy as np

    f = np.zeros(4 * 4 + 4 * 5, dtype=np.float32)
    f[:16] = np.asarray(mvp, dtype=np.float64).T.reshape(-1)  # column-major
    f[16:20], f[20:24], f[24:28], f[28:32], f[32:36] = eye, light, weights, extra, srange
    i = np.array(list(dims) + list(mode), dtype=np.int32)
    w = np.zeros((3, 4), dtype=np.float32)
    w[:, :3] = to_world
    return f.tobytes() + i.tobytes() + w.tobytes()
