"""VolumeRenderer: exact projected tetrahedra with the gpu module, in sorted order.

Design (see bench/frame.py for the measurements behind it): ray/tet exit per fragment with
vertex pulling. Static data, uploaded once per mesh: point positions, the tets' point
indices and per-tet planes + affine scalar/gradient fields (packing.py), all RGBA32F data
textures (Blender's Python API uploads only FLOAT data; indices are exact float32 integers,
hence at most 2**24 points/tets). Per frame the only upload is the draw order itself, one
R32F texel per tet: the vertex shader derives draw slot, tet and corner from gl_VertexID
(12 vertices per tet, back faces culled), so no index buffer is rebuilt.
Transfer-function changes replace the three table textures; lighting is uniforms.

Cyclic groups (``group_spans``, positions in ``order``) are drawn exactly by depth peeling
restricted to the group's tets: each pass finds, per pixel, the farthest group fragment in
front of the previous layer (R32F target, depth test GREATER), then composites exactly that
fragment: two draws of the group's tets per layer. By default a group is peeled until a
layer finds no fragment (the layer target is read back after layers 1, 2, 4, 8, ...; the group
size bounds it, since a ray meets each convex tet at most once). An explicit ``max_layers``
caps the passes per group; a group that still had fragments at the cap is counted in
``last_peel["truncated_groups"]`` (reported by the panel and the CLI), never dropped silently.
Spans are drawn in order of their position in the sort, whatever order they come in.
"""
from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from ..core.optics.lighting import as_light
from . import packing
from .shaders import get_shader, params_block



class _Frame(NamedTuple):
    """One draw's view in the renderer's shifted object space."""

    view: np.ndarray       # (4, 4) world -> eye
    proj: np.ndarray       # (4, 4) eye -> clip
    to_world: np.ndarray   # (4, 4) shifted object space -> world
    eye_obj: np.ndarray    # (4,) eye point (w = 1) or viewing direction (w = 0), object space
    light_obj: np.ndarray  # (3,) unit vector towards the light, object space
    light: object          # core.optics.lighting.Light


def _eye_from_matrices(view: np.ndarray, proj: np.ndarray) -> np.ndarray:
    """World-space eye point (w = 1) for a perspective projection, else the viewing
    direction (w = 0)."""
    inv = np.linalg.inv(view)
    if abs(proj[3, 3]) < 1e-12 and abs(proj[3, 2]) > 1e-12:
        return inv @ np.array([0.0, 0.0, 0.0, 1.0])
    d = inv[:3, :3] @ np.array([0.0, 0.0, -1.0])
    return np.array([*d, 0.0])


class VolumeRenderer:
    """Draws one tetrahedral mesh into the currently bound framebuffer."""

    def __init__(self):
        self.mesh = None
        self._static = None  # numpy arrays waiting to be uploaded
        self._tables = None
        self._gpu = {}  # GPU objects, created lazily in draw()
        self.n_real = 0
        self.table_info = None
        self.last_timings = {}
        self.last_peel = dict(groups=0, layers=0, max_group_layers=0, truncated_groups=0)

    # ---- data ---------------------------------------------------------------
    def set_mesh(self, mesh, field_name: str | None = None, *, values=None, gradients=None,
                 real_mask=None, cell_values=None, interpolate_cells: bool = False, lit: bool = True):
        """Pack ``mesh`` for drawing. ``real_mask`` (m,) bool marks real cells; cells that
        are False (imaginary cells of a convexified mesh) are never drawn. A cell field (or
        ``cell_values`` (m,)) is drawn constant in each tet unless ``interpolate_cells``.
        ``lit=False`` skips the gradient field (zero): only for drawing without diffuse and
        specular light."""
        if values is None and cell_values is None:
            names = mesh.field_names
            if field_name is None:
                if len(names) != 1:
                    raise ValueError(f"choose a field: the mesh has {sorted(names)}")
                field_name = names[0]
            if field_name not in names:
                raise KeyError(f"field {field_name!r} not in mesh (has {sorted(names)})")
            values = mesh.point_values(field_name)
            if field_name in mesh.cell_data and not interpolate_cells:
                cell_values = mesh.cell_data[field_name]
        if values is None:  # explicit cell values: light by their interpolation to the points
            from ..core.mesh.tetmesh import cell_to_points

            values = cell_to_points(mesh.tets, mesh.volumes, np.asarray(cell_values, float), mesh.n_points)
        values = np.asarray(values, dtype=np.float64)
        origin = mesh.bounds.mean(axis=0)
        # Planes and barycentric gradients depend on the geometry only: kept across fields
        # and series steps that share the points and tets arrays (held here, so ids stay valid).
        gkey = (id(mesh.points), id(mesh.tets), tuple(origin))
        if getattr(self, "_geometry", (None,))[0] != gkey:
            self._geometry = (gkey, packing.tet_geometry(mesh, origin), (mesh.points, mesh.tets))
        geometry = self._geometry[1]
        if gradients is None and not lit:
            gradients = np.zeros((mesh.n_points, 3))
        elif gradients is None:  # the reference renderer's gradients (unit, volume-weighted)
            from ..core.mesh.gradients import vertex_gradients

            gradients = vertex_gradients(mesh.points, mesh.tets, values, mesh.volumes,
                                         grad_lambda=geometry["grad_lambda"])
        self.real = np.ones(mesh.n_tets, bool) if real_mask is None else np.asarray(real_mask, bool)
        if self.real.shape != (mesh.n_tets,):
            raise ValueError(f"real_mask has shape {self.real.shape}, expected ({mesh.n_tets},)")
        self.all_real = bool(self.real.all())
        self.origin = origin
        self.mesh = mesh
        self._static = dict(
            tet_data=packing.pack_tets(mesh, values, np.asarray(gradients, float), self.origin, cell_values, geometry),
            tet_verts=packing.tet_vertex_texels(mesh),
            points=packing.point_texels(mesh, self.origin),
        )
        self._drop("tet_data", "tet_verts", "points", "batch")
        self.n_batch = 0

    def set_tables(self, table, s_range=None, ref_length=None):
        """Use a PreintegrationTable (tex0..2, (nl, ns_b, ns_f, 4) float32) without touching
        the geometry."""
        t0, t1, t2 = (np.ascontiguousarray(getattr(table, k), dtype=np.float32) for k in ("tex0", "tex1", "tex2"))
        if not (t0.shape == t1.shape == t2.shape) or t0.ndim != 4 or t0.shape[3] != 4:
            raise ValueError(f"tables must be three equal (nl, ns, ns, 4) arrays, got {t0.shape}, {t1.shape}, {t2.shape}")
        lo, hi = s_range if s_range is not None else (table.lo, table.hi)
        if not hi > lo:
            raise ValueError(f"scalar range must be increasing, got ({lo}, {hi})")
        ref = float(ref_length if ref_length is not None else table.ref_length)
        if not ref > 0:
            raise ValueError(f"ref_length must be positive, got {ref}")
        nl, nsb, nsf, _ = t0.shape
        self.table_info = dict(lo=float(lo), hi=float(hi), ref_length=ref, dims=(nsf, nsb, nl))
        self._tables = (t0, t1, t2)
        self._drop("table0", "table1", "table2")

    def _drop(self, *keys):
        for k in keys:
            self._gpu.pop(k, None)

    def free(self):
        """Release GPU objects (they are recreated on the next draw)."""
        self._gpu.clear()

    # ---- GPU objects --------------------------------------------------------
    def _upload_static(self):
        from . import textures as T

        g = self._gpu
        if "tet_data" not in g:
            import gpu

            limit = gpu.capabilities.max_texture_size_get()
            rows = self._static["tet_data"].shape[0]
            if rows > limit or packing.TEXTURE_WIDTH > limit:
                raise ValueError(f"mesh too large for this GPU: {self.mesh.n_tets} tets need a "
                                 f"{packing.TEXTURE_WIDTH} x {rows} data texture, the limit is {limit}")
            g["tet_data"] = T.texture_2d(self._static["tet_data"], "RGBA32F")
            g["tet_verts"] = T.texture_2d(self._static["tet_verts"], "RGBA32F")
            g["points"] = T.texture_2d(self._static["points"], "RGBA32F")
        if "table0" not in g:
            for i, t in enumerate(self._tables):
                g[f"table{i}"] = T.texture_3d_rgba(t)
        if "dummy_depth" not in g:
            g["dummy_depth"] = T.texture_r32f(1, 1, 1.0)

    def _batch(self, n_slots: int):
        from . import textures as T

        if self._gpu.get("batch") is None or self.n_batch < n_slots:
            self.n_batch = max(n_slots, 1)
            self._gpu["batch"] = T.procedural_batch(packing.VERTS_PER_TET * self.n_batch)
        return self._gpu["batch"]

    # ---- frame --------------------------------------------------------------
    def prepare_order(self, order, group_spans=None):
        """Keep the real tets of ``order`` and remap the group spans: (order, spans).

        Entries outside [0, n_tets) are imaginary cells (a convexified mesh's sort numbers
        them after the real tets), as are tets whose ``real_mask`` is False: none is drawn."""
        order = np.asarray(order, dtype=np.int64)
        if order.ndim != 1:
            raise ValueError(f"order must be a 1D array of cell indices, got shape {order.shape}")
        spans = np.zeros((0, 2), np.int64) if group_spans is None else np.asarray(group_spans, np.int64).reshape(-1, 2)
        if len(spans) and (spans.min() < 0 or spans.max() > len(order) or np.any(spans[:, 1] < spans[:, 0])):
            raise ValueError(f"group_spans must be [start, end) positions in order (length {len(order)})")
        spans = spans[np.argsort(spans[:, 0], kind="stable")]  # drawn walking the order
        if np.any(spans[1:, 0] < spans[:-1, 1]):
            raise ValueError("group_spans overlap: each position in order belongs to one group at most")
        m = self.mesh.n_tets
        if len(order) == 0 or (self.all_real and order.min() >= 0 and order.max() < m):
            keep = None  # the common case (no imaginary cells): nothing to filter
        else:
            inside = (order >= 0) & (order < m)
            keep = inside.copy()
            keep[inside] = self.real[order[inside]]
        if keep is not None and not keep.all():
            pos = np.concatenate([[0], np.cumsum(keep)])
            order = order[keep]
            spans = pos[spans]
        spans = spans[spans[:, 1] - spans[:, 0] > 1]  # one tet alone is already ordered
        return order, spans

    def draw(self, view_matrix, projection_matrix, order, group_spans=None, model_matrix=None,
             light=None, eye_or_direction=None, depth_test="NONE", max_layers=None):
        """Draw the tets ``order`` (back to front) into the bound framebuffer.

        view/projection: 4x4 (OpenGL conventions, world -> eye -> clip); model_matrix: the
        object's matrix_world (identity if None). eye_or_direction: world-space homogeneous
        4-vector (w = 1 eye point, w = 0 viewing direction); derived from the matrices if None.
        light: core.optics.lighting.Light (or what its ``as_light`` takes); a fixed light's
        ``direction`` points towards the light in world space, None is a headlight. Segment
        lengths are measured in world units (the transfer function's density is per world
        unit), so a scaled object looks like its baked copy.
        """
        import gpu

        if self.mesh is None or self._tables is None:
            raise RuntimeError("set_mesh() and set_tables() must be called before draw()")
        t0 = time.perf_counter()
        order, spans = self.prepare_order(order, group_spans)
        if len(order) == 0:
            return
        frame = self._frame(view_matrix, projection_matrix, model_matrix, eye_or_direction, as_light(light))
        self._upload_static()
        from . import textures as T

        texels = packing.order_texels(order)
        t1 = time.perf_counter()
        order_tex = T.texture_2d(texels, "R32F")
        t2 = time.perf_counter()
        bind, draw_slots = self._pipeline(frame, order_tex, len(order))
        saved_blend, saved_depth, saved_mask = gpu.state.blend_get(), gpu.state.depth_test_get(), gpu.state.depth_mask_get()
        try:
            # draw front faces only; a mirroring transform flips the screen winding
            gpu.state.face_culling_set("FRONT" if np.linalg.det(frame.to_world[:3, :3]) < 0 else "BACK")
            gpu.state.depth_mask_set(False)
            gpu.state.depth_test_set(depth_test)
            gpu.state.blend_set("ALPHA_PREMULT")
            self.last_peel = self._draw_in_order(spans, len(order), bind, draw_slots, depth_test, max_layers)
            t3 = time.perf_counter()
            # CPU seconds of the last frame: index build, order upload, draw submission
            self.last_timings = dict(index=t1 - t0, upload=t2 - t1, submit=t3 - t2)
        finally:
            gpu.state.face_culling_set("NONE")
            gpu.state.blend_set(saved_blend)
            gpu.state.depth_test_set(saved_depth)
            gpu.state.depth_mask_set(saved_mask)

    def _frame(self, view_matrix, projection_matrix, model_matrix, eye_or_direction, lt) -> "_Frame":
        """The view in the renderer's shifted object space: matrices, eye and light."""
        view = np.asarray(view_matrix, float).reshape(4, 4)
        proj = np.asarray(projection_matrix, float).reshape(4, 4)
        model = np.eye(4) if model_matrix is None else np.asarray(model_matrix, float).reshape(4, 4)
        shift = np.eye(4)
        shift[:3, 3] = self.origin
        to_world = model @ shift  # shifted object space -> world
        inv = np.linalg.inv(to_world)
        eye = _eye_from_matrices(view, proj) if eye_or_direction is None else np.asarray(eye_or_direction, float)
        eye_obj = inv @ eye
        if eye[3] != 0:
            eye_obj = np.array([*(eye_obj[:3] / eye_obj[3]), 1.0])
        # L is a unit world vector; gradients are in object space. For rotations and uniform
        # scales the object-space unit vector M^-1 L / |M^-1 L| gives the same G.L.
        light_obj = inv[:3, :3] @ np.asarray((0.0, 0.0, 1.0) if lt.direction is None else lt.direction, float)
        light_obj = light_obj / (np.linalg.norm(light_obj) or 1.0)
        return _Frame(view, proj, to_world, eye_obj, light_obj, lt)

    def _params(self, frame: "_Frame", mode: int):
        """The shader's uniform block for one pass (mode 0: plain, 1/2: peeling passes)."""
        import gpu

        ti, lt, proj = self.table_info, frame.light, frame.proj
        block = params_block(
            proj @ frame.view @ frame.to_world,
            frame.eye_obj,
            [*frame.light_obj, 1.0 if lt.direction is None else 0.0],
            [lt.ambient, lt.diffuse, lt.specular, lt.exponent],
            [-1.0 if lt.weight is None else float(lt.weight), ti["ref_length"], 0.0, 0.0],
            [ti["lo"], 1.0 / (ti["hi"] - ti["lo"]), proj[2, 2], proj[2, 3]],
            [*ti["dims"], packing.TEXTURE_WIDTH],
            [mode, self._clip_mode(proj), 0, 0],
            frame.to_world[:3, :3],
        )
        return gpu.types.GPUUniformBuf(gpu.types.Buffer("FLOAT", len(block) // 4, np.frombuffer(block, np.float32)))

    def _pipeline(self, frame: "_Frame", order_tex, n_slots: int):
        """(bind(mode, layer_tex) -> uniform buffer to keep alive, draw_slots(a, b)) for this frame."""
        batch = self._batch(n_slots)
        shader = get_shader()
        g = self._gpu

        def bind(mode, layer_tex):
            ubo = self._params(frame, mode)
            shader.bind()
            shader.uniform_block("P", ubo)
            shader.uniform_sampler("tet_data", g["tet_data"])
            shader.uniform_sampler("tet_verts", g["tet_verts"])
            shader.uniform_sampler("points_tex", g["points"])
            shader.uniform_sampler("order_tex", order_tex)
            for i in range(3):
                shader.uniform_sampler(f"table{i}", g[f"table{i}"])
            shader.uniform_sampler("layer_depth", layer_tex)
            shader.uniform_sampler("clip_depth", self._clip_texture())
            return ubo  # keep alive until drawn

        def draw_slots(a, b):
            if b > a:
                batch.draw_range(shader, elem_start=packing.VERTS_PER_TET * a,
                                 elem_count=packing.VERTS_PER_TET * (b - a))

        return bind, draw_slots

    def _draw_in_order(self, spans, n_slots, bind, draw_slots, depth_test, max_layers) -> dict:
        """Slots back to front: runs between groups in one draw each, every cyclic group by
        depth peeling. Returns the peeling statistics (``last_peel``)."""
        dummy = self._gpu["dummy_depth"]
        ubo = bind(0, dummy)
        start = 0
        peel = dict(groups=len(spans), layers=0, max_group_layers=0, truncated_groups=0)
        for a, b in spans:  # a few groups: loop over groups, not cells
            draw_slots(start, a)
            layers, truncated = self._draw_group_peeled(a, b, bind, draw_slots, depth_test, max_layers)
            peel["layers"] += layers
            peel["max_group_layers"] = max(peel["max_group_layers"], layers)
            peel["truncated_groups"] += int(truncated)
            ubo = bind(0, dummy)
            start = b
        draw_slots(start, n_slots)
        del ubo
        return peel

    # ---- opaque depth clip (final renders, viewport) -------------------------------
    def set_depth_clip(self, distance=None):
        """End every ray segment at an opaque surface: ``distance`` (H, W) float, the
        surface's view-axis depth (distance from the camera plane along the view direction,
        Blender's Z pass; ``inf`` where nothing is hit), rows bottom first as the framebuffer
        (pixel (x, y) of the viewport is texel (x, y)). None switches clipping off."""
        self._gpu.pop("clip_tex", None)
        if distance is None:
            self.clip_distance = None
            return
        d = np.asarray(distance, dtype=np.float32)
        if d.ndim != 2:
            raise ValueError(f"depth clip must be an (H, W) array, got shape {d.shape}")
        self.clip_distance = np.where(np.isfinite(d), d, np.float32(3.0e38))[..., None]

    def _clip_mode(self, proj) -> int:
        """0: no clip, 1: perspective (clip w is the view depth), 2: orthographic."""
        if getattr(self, "clip_distance", None) is None:
            return 0
        return 1 if abs(proj[3, 3]) < 1e-12 else 2

    def _clip_texture(self):
        from . import textures as T

        if getattr(self, "clip_distance", None) is None:
            return self._gpu["dummy_depth"]
        if "clip_tex" not in self._gpu:
            self._gpu["clip_tex"] = T.texture_2d(self.clip_distance, "R32F")
        return self._gpu["clip_tex"]

    def _draw_group_peeled(self, a, b, bind, draw_slots, depth_test, max_layers):
        """Composite slots [a, b) back to front per pixel by depth peeling until a layer is
        empty (or ``max_layers``). Returns (layers drawn, whether fragments were left)."""
        import gpu
        from . import textures as T

        x, y, w, h = gpu.state.viewport_get()
        fw, fh = x + w, y + h
        key = ("peel", fw, fh)
        if self._gpu.get("peel_key") != key:
            self._gpu["peel_key"] = key
            self._gpu["peel_tex"] = [T.texture_r32f(fw, fh, 1.0), T.texture_r32f(fw, fh, 1.0)]
            self._gpu["peel_depth"] = gpu.types.GPUTexture((fw, fh), format="DEPTH_COMPONENT32F")
            self._gpu["peel_fb"] = [
                gpu.types.GPUFrameBuffer(depth_slot=self._gpu["peel_depth"], color_slots=t)
                for t in self._gpu["peel_tex"]
            ]
        tex, fbs = self._gpu["peel_tex"], self._gpu["peel_fb"]
        cap = b - a if max_layers is None else min(int(max_layers), b - a)
        prev, cur = 0, 1
        with fbs[prev].bind():
            fbs[prev].clear(color=(1.0, 1.0, 1.0, 1.0))

        def peel(src, dst):  # the farthest fragment in front of layer src, into dst
            with fbs[dst].bind():
                fbs[dst].clear(color=(0.0, 0.0, 0.0, 0.0), depth=0.0)
                gpu.state.viewport_set(x, y, w, h)
                gpu.state.blend_set("NONE")
                gpu.state.depth_test_set("GREATER")
                gpu.state.depth_mask_set(True)
                ubo = bind(1, tex[src])
                draw_slots(a, b)
                del ubo

        layer, check = 0, 1
        while True:
            if layer == check:  # was the last layer empty? (read back after 1, 2, 4, ... layers)
                if not _any_fragment(tex[prev], x, y, w, h):
                    return layer, False
                check *= 2
            if layer == cap:
                if cap == b - a:  # no ray meets more of the group's tets
                    return layer, False
                peel(prev, cur)  # one more peel, not composited: was anything left?
                return layer, _any_fragment(tex[cur], x, y, w, h)
            layer += 1
            peel(prev, cur)
            gpu.state.depth_mask_set(False)
            gpu.state.depth_test_set(depth_test)
            gpu.state.blend_set("ALPHA_PREMULT")
            ubo = bind(2, tex[cur])
            draw_slots(a, b)
            del ubo
            prev, cur = cur, prev


def _any_fragment(tex, x, y, w, h) -> bool:
    """Whether a peel target (R32F, cleared to 0, fragment depths > 0) holds a fragment in
    the viewport rectangle."""
    buf = tex.read()
    a = np.array(buf.to_list() if not hasattr(buf, "__array_interface__") else buf, dtype=np.float32)
    a = a.reshape(tex.height, tex.width, -1)[y:y + h, x:x + w, 0]
    return bool((a > 0).any())
