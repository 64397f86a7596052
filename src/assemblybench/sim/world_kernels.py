"""Warp kernels that keep a batch's per-interval bookkeeping on the device.

Every interval of a rollout, for every world: set the moving part's commanded
velocity, run the substeps, then record the executed pose, whether the part
touched anything, and whether the simulation blew up. Doing this in kernels
instead of on the host means a whole batch runs without copying state back
between intervals (on CUDA the interval replays as one captured graph), and
the CPU runs the very same code.

A blow-up is, in this order of tests:

1. a non-finite pose,
2. a position farther than ``far_limit`` from the scene's centre,
3. an interval whose largest vertex displacement exceeds ``allowed``
   (``blowup_jump_factor`` x the commanded displacement + ``blowup_jump_slack``
   x the part's size, precomputed per interval on the host).

A blown-up world's remaining poses repeat its last sane pose and its contacts
stay unflagged; its part is parked far outside the scene with zero velocity,
so that (often deep in a fixed part when it blew up) it costs no more contacts.
"""

# no `from __future__ import annotations`: warp reads the kernels' annotations as objects

NOT_BLOWN_UP, NON_FINITE, FAR_OUTSIDE, JUMPED = 0, 1, 2, 3

_KERNELS: dict = {}


def kernels() -> dict:
    """The compiled kernels (built on first use, so importing this module needs no warp)."""
    if not _KERNELS:
        _KERNELS.update(_build())
    return _KERNELS


def _build() -> dict:
    import warp as wp

    @wp.kernel
    def set_velocities(
        step: wp.array(dtype=wp.int32),
        commanded: wp.array3d(dtype=wp.float32),  # (T - 1, worlds, 6): v_com, omega
        bodies: wp.array(dtype=wp.int32),
        alive: wp.array(dtype=wp.int32),
        body_qd: wp.array(dtype=wp.spatial_vector),
    ):
        w = wp.tid()
        k = step[0]
        b = bodies[w]
        if alive[w] == 0:
            body_qd[b] = wp.spatial_vector(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            return
        c = commanded
        body_qd[b] = wp.spatial_vector(c[k, w, 0], c[k, w, 1], c[k, w, 2], c[k, w, 3], c[k, w, 4], c[k, w, 5])

    @wp.kernel
    def mark_contacts(
        count: wp.array(dtype=wp.int32),
        shape0: wp.array(dtype=wp.int32),
        shape1: wp.array(dtype=wp.int32),
        point0: wp.array(dtype=wp.vec3),
        point1: wp.array(dtype=wp.vec3),
        normal: wp.array(dtype=wp.vec3),
        margin0: wp.array(dtype=wp.float32),
        margin1: wp.array(dtype=wp.float32),
        shape_body: wp.array(dtype=wp.int32),
        body_q: wp.array(dtype=wp.transform),
        tolerance: float,
        flags: wp.array(dtype=wp.int32),
        peak_count: wp.array(dtype=wp.int32),
    ):
        """flags[body] = 1 for every body with a contact closer than `tolerance`; peak_count
        keeps the largest contact count seen (above the buffer's capacity: contacts were dropped)."""
        tid = wp.tid()
        if tid == 0:
            wp.atomic_max(peak_count, 0, count[0])
        if tid >= count[0]:
            return
        sa = shape0[tid]
        sb = shape1[tid]
        if sa < 0 or sb < 0:
            return
        ba = shape_body[sa]
        bb = shape_body[sb]
        xa = wp.transform_identity()
        xb = wp.transform_identity()
        if ba >= 0:
            xa = body_q[ba]
        if bb >= 0:
            xb = body_q[bb]
        pa = wp.transform_point(xa, point0[tid])
        pb = wp.transform_point(xb, point1[tid])
        d = wp.dot(normal[tid], pb - pa) - margin0[tid] - margin1[tid]
        if d < tolerance:
            if ba >= 0:
                flags[ba] = 1
            if bb >= 0:
                flags[bb] = 1

    @wp.kernel
    def track_reducer(
        reducer_count: wp.array(dtype=wp.int32),
        reducer_overflows: wp.array(dtype=wp.int32),
        hashtable_failures: wp.array(dtype=wp.int32),
        triangle_pairs: wp.array(dtype=wp.int32),
        peak: wp.array(dtype=wp.int32),
    ):
        """After a collision pass: the largest reduction-buffer use, dropped candidates, failed
        hash-table inserts and triangle-pair count seen so far (Newton zeroes them every pass)."""
        wp.atomic_max(peak, 0, reducer_count[0])
        wp.atomic_max(peak, 1, reducer_overflows[0])
        wp.atomic_max(peak, 2, hashtable_failures[0])
        wp.atomic_max(peak, 3, triangle_pairs[0])

    @wp.func
    def parked(x: wp.transform):
        """`x` moved far out of any scene (scenes span about 10 simulation units)."""
        return wp.transform(wp.transform_get_translation(x) + wp.vec3(1.0e4, 1.0e4, 1.0e4), wp.transform_get_rotation(x))

    @wp.func
    def finite_transform(x: wp.transform):
        p = wp.transform_get_translation(x)
        q = wp.transform_get_rotation(x)
        ok = wp.isfinite(p[0]) and wp.isfinite(p[1]) and wp.isfinite(p[2])
        return ok and wp.isfinite(q[0]) and wp.isfinite(q[1]) and wp.isfinite(q[2]) and wp.isfinite(q[3])

    @wp.kernel
    def record_interval(
        step: wp.array(dtype=wp.int32),
        bodies: wp.array(dtype=wp.int32),
        body_q: wp.array(dtype=wp.transform),
        body_qd: wp.array(dtype=wp.spatial_vector),
        flags: wp.array(dtype=wp.int32),
        verts: wp.array(dtype=wp.vec3),  # moving parts' collision vertices, simulation units
        vert_start: wp.array(dtype=wp.int32),
        vert_count: wp.array(dtype=wp.int32),
        centre: wp.array(dtype=wp.vec3),
        far_limit: wp.array(dtype=wp.float32),
        allowed: wp.array2d(dtype=wp.float32),  # (T - 1, worlds)
        history: wp.array2d(dtype=wp.transform),  # (T, worlds); row 0 holds the start poses
        contact: wp.array2d(dtype=wp.int32),  # (T, worlds)
        alive: wp.array(dtype=wp.int32),
        fail_code: wp.array(dtype=wp.int32),
        fail_step: wp.array(dtype=wp.int32),
        fail_moved: wp.array(dtype=wp.float32),
    ):
        w = wp.tid()
        k = step[0]
        b = bodies[w]
        before = history[k, w]
        if alive[w] == 0:
            history[k + 1, w] = before
            body_q[b] = parked(before)
            body_qd[b] = wp.spatial_vector(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            flags[b] = 0
            return
        contact[k + 1, w] = flags[b]
        flags[b] = 0
        after = body_q[b]
        code = int(NOT_BLOWN_UP)
        moved = float(0.0)
        if not finite_transform(after):
            code = int(NON_FINITE)
        elif wp.length(wp.transform_get_translation(after) - centre[w]) > far_limit[w]:
            code = int(FAR_OUTSIDE)
        else:
            for i in range(vert_start[w], vert_start[w] + vert_count[w]):
                v = verts[i]
                moved = wp.max(moved, wp.length(wp.transform_point(after, v) - wp.transform_point(before, v)))
            if moved > allowed[k, w]:
                code = int(JUMPED)
        if code == int(NOT_BLOWN_UP):
            history[k + 1, w] = after
            return
        alive[w] = 0
        fail_code[w] = code
        fail_step[w] = k
        fail_moved[w] = moved
        history[k + 1, w] = before  # keep the last sane pose
        body_q[b] = parked(before)
        body_qd[b] = wp.spatial_vector(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    @wp.kernel
    def advance(step: wp.array(dtype=wp.int32)):
        step[0] = step[0] + 1

    return {
        "set_velocities": set_velocities,
        "mark_contacts": mark_contacts,
        "track_reducer": track_reducer,
        "record_interval": record_interval,
        "advance": advance,
    }


def blowup_message(code: int, step: int, moved: float, commanded: float):
    """The rollouts table's text for a `record_interval` failure code."""
    if code == NON_FINITE:
        return f"non-finite pose after interval {step}"
    if code == FAR_OUTSIDE:
        return f"pose far outside the scene after interval {step}"
    if code == JUMPED:
        return f"interval {step} moved {moved:.3g} sim units, commanded {commanded:.3g}"
    return None
