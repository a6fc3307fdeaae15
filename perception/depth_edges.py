"""Instance segmentation on the organized depth image: cut at depth jumps and concave creases.

The ``depth_edges`` method of ``proposals.segmentation`` (settings ``proposals.segmentation.depth_edges``).
It works on the pixel grid of the overhead camera's organized world XYZ image, where neighbouring
pixels are neighbouring surface points, instead of on a radius graph of the cloud (``euclidean``,
which joins every two objects that touch):

1. *Object pixels*: valid pixels inside the cloud's volume (the table volume) higher than
   ``table_distance`` over the fitted table plane, plus the pixels higher than ``low_height``
   connected to them (hysteresis: thin wire clips 3-5 mm high stay whole under 0.5 mm depth noise).
2. *Pair tests*: along image rows and columns, each pair of 4-neighbour object pixels is tested on
   the inverse depth ``q = 1 / depth`` (camera z), in which every plane is a linear function of the
   pixel coordinates, so convexity seen from the camera is the sign of its second difference
   (LCCP's convexity criterion, Stein et al. 2014, on the image grid). ``q`` is first averaged over
   each pixel's 3 x 3 neighbours within ``smoothing_range`` in depth. Slopes ``s_L`` behind the
   pair and ``s_R`` beyond it are taken over up to ``lever_length`` on each side (in pixels of the
   objects' median depth; object pixels less than ``max_gap`` apart), and ``s_X`` across the pair:

   - *concave crease* where the surface turns toward the camera, ``s_R - s_L > tan(concave_deg) /
     (f depth)``: two touching objects meet in such a valley (a box's side face and the top of the
     box beside it), while an object's own edges are convex (its top and its visible side face);
   - *depth jump* where the step across the pair exceeds what the slopes on both sides explain,
     ``|s_X - (s_L + s_R) / 2| - |s_R - s_L| / 2 > jump / depth^2``, or the pixels are farther
     apart than ``max_gap`` in 3-D: occlusion boundaries between objects of different heights.

   A pair that passes neither test is *connected*.
3. *Segments*: pixels of no pair whose test statistic reaches ``seed_margin`` of its threshold are
   grouped into seeds (connected components); the other pixels join the seed they are connected
   to (through their lowest-weight uncut pair); pixels reached by none form components of their
   own. Two adjacent segments whose shared boundary is more than ``merge_connected`` connected
   pairs merge (a gap in a cut line does not merge two objects, a stray cut inside one does not
   split it).
4. *Fragments*: segments smaller than ``fragment_area`` (steep side faces seen nearly edge-on,
   pixels left between cuts) join the segment most of their ``fragment_neighbours`` nearest pixels
   of larger segments within ``fragment_radius`` (3-D) belong to.
5. *Seen-through parts*: a segment lying lower (mean height) than an adjacent segment of at least
   ``contain_min_area``, with ``contain_share`` of its pixels inside that segment's footprint
   (the convex hull of its x, y), joins it: the floor and far walls of a mesh basket seen through
   its open top, the floor of a perforated box seen through its lid. And a lower segment
   surrounded by thin higher ones (mean width under ``rim_width``) that stand on its footprint
   (within ``rim_margin`` of its hull), with ``contain_share`` of its pixels inside their joint
   hull, joins them: a basket's floor and the separate pieces of its walls around it.
6. Each cloud point takes its pixel's label (``cloud_pixel``); instances with fewer than
   ``min_cluster_points`` cloud points are :data:`~perception.segmentation.NOISE`; ids 0, 1, ... by
   decreasing size. The labelled object pixels, voxelized to ``image_voxel``, are the
   segmentation's ``dense_points`` / ``dense_labels``; ``pixel_labels`` is the label image.

Areas are image areas: pixels times the squared pixel footprint at the objects' median depth
(1.4 mm at the shipped sensor's 1032 x 772 pixels and 1.3 m), so the settings hold at any resolution.

Known limits: two touching objects whose faces meet flush in one plane (equal-height tops, aligned
side faces) show no jump and no crease; an object seen in two pieces on either side of an occluder
stays two instances; what lies inside a basket or shows through a ring's hole joins it; wires
touching another object are too thin for the crease test; a non-convex object splits at its own
concave creases (a bottle's shoulder).
Everything is vectorized numpy / scipy (the only Python loops run over segments, not pixels).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

from executive.config import SegmentationConfig
from perception.geometry import fit_table_plane, voxel_downsample
from perception.segmentation import NOISE, TABLE, Segmentation, _instances

#: Directions of the pair tests: along image columns (x of the image, focal length K[0, 0]) and rows (K[1, 1]).
_AXES = (1, 0)


def _shift(a: np.ndarray, dr: int, dc: int, fill) -> np.ndarray:
    """``out[r, c] = a[r + dr, c + dc]`` (``fill`` outside; all ``fill`` for a shift of the whole image or more)."""
    out = np.full_like(a, fill)
    H, W = a.shape[:2]
    if abs(dr) >= H or abs(dc) >= W:
        return out
    out[max(-dr, 0):H + min(-dr, 0), max(-dc, 0):W + min(-dc, 0)] = a[max(dr, 0):H + min(dr, 0), max(dc, 0):W + min(dc, 0)]
    return out


def object_mask(xyz: np.ndarray, lo: np.ndarray, hi: np.ndarray, n: np.ndarray, c: float, high: float, low: float) -> tuple[np.ndarray, np.ndarray]:
    """Object pixels (H, W) bool of a world XYZ image and their heights [m] over the plane ``n . x = c``.

    Pixels inside the box ``[lo, hi]`` higher than ``high`` [m], plus those higher than ``low`` [m]
    4-connected to them through pixels higher than ``low``.
    """
    with np.errstate(invalid="ignore"):
        height = (xyz @ n - c).astype(np.float32)
        inside = np.all((xyz >= lo) & (xyz <= hi), axis=-1)  # NaN compares False: invalid pixels drop out
        strong = inside & (height > high)
        if low >= high:
            return strong, height
        weak = inside & (height > low)
    comp, n_comp = ndimage.label(weak)
    keep = np.zeros(n_comp + 1, dtype=bool)
    keep[np.unique(comp[strong])] = True
    keep[0] = False
    return keep[comp], height


def _smooth(q: np.ndarray, obj: np.ndarray, tau: float) -> np.ndarray:
    """Mean of ``q`` over each object pixel's 3 x 3 object neighbours within ``tau`` of it."""
    acc = q.copy()
    cnt = np.ones_like(q)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            qs = _shift(q, dr, dc, np.float32(0.0))
            ok = _shift(obj, dr, dc, False) & (np.abs(qs - q) < tau)
            acc += np.where(ok, qs, 0.0)
            cnt += ok
    return np.where(obj, acc / cnt, 0.0).astype(np.float32)


def pair_tests(q: np.ndarray, obj: np.ndarray, step: np.ndarray, depth: np.ndarray, focal_px: float, axis: int,
               cfg, lever_px: int) -> dict[str, np.ndarray]:
    """The concave-crease and depth-jump tests of every pair (p, p + 1 along ``axis``) of object pixels.

    ``q`` (H, W) smoothed inverse depth [1/m], ``step`` the 3-D distance [m] from each pixel to the
    next along ``axis`` (inf where undefined), ``depth`` [m], ``focal_px`` the focal length along
    ``axis`` [px]; ``cfg`` the ``depth_edges`` settings, ``lever_px`` the slopes' reach [px].
    Returns (H, W) arrays indexed by the pair's first pixel: ``pair`` (both object pixels), ``concave``, ``jump``, ``cut`` and the
    pair weight ``w`` (the larger test statistic over its threshold; cut where >= 1; inf across gaps).
    """
    dr, dc = (0, 1) if axis == 1 else (1, 0)
    K = lever_px
    pair = obj & _shift(obj, dr, dc, False)
    qj = _shift(q, dr, dc, np.float32(0.0))
    s_x = qj - q
    near = step <= cfg.max_gap

    def lever(sign: int) -> tuple[np.ndarray, np.ndarray]:
        # Slope per pixel over the longest run (<= K) of object pixels behind i (sign -1) or beyond j (+1).
        slope = np.zeros_like(q)
        ok = pair.copy()
        got = np.zeros(q.shape, dtype=bool)
        base = q if sign < 0 else qj
        for m in range(1, K + 1):
            o = -m if sign < 0 else m + 1  # offset of the lever's end pixel from i
            s = -m if sign < 0 else m  # offset of the step (pair index) that reaches it
            ok = ok & _shift(obj, o * dr, o * dc, False) & _shift(near, s * dr, s * dc, False)
            qm = _shift(q, o * dr, o * dc, np.float32(0.0))
            slope = np.where(ok, (base - qm) / m if sign < 0 else (qm - base) / m, slope)
            got |= ok
        return slope, got

    s_l, g_l = lever(-1)
    s_r, g_r = lever(+1)
    s_l = np.where(g_l, s_l, s_x)
    s_r = np.where(g_r, s_r, s_x)
    kappa = s_r - s_l
    jump_stat = np.abs(s_x - 0.5 * (s_l + s_r)) - 0.5 * np.abs(kappa)
    d = np.where(obj, depth, np.float32(1.0))
    k_thr = np.float32(np.tan(np.radians(cfg.concave_deg)) / focal_px) / d
    j_thr = np.float32(cfg.jump) / (d * d)
    lever_ok = g_l | g_r
    concave = pair & lever_ok & (kappa > k_thr)
    jump = pair & ((jump_stat > j_thr) | ~near)
    w = np.maximum(np.where(lever_ok, np.maximum(kappa, 0.0) / k_thr, 0.0), jump_stat / j_thr)
    w = np.where(pair & near, w, np.inf).astype(np.float32)
    return {"pair": pair, "concave": concave, "jump": jump, "cut": concave | jump, "w": w}


def _grow(labels: np.ndarray, obj: np.ndarray, tests: dict[int, dict]) -> np.ndarray:
    """Unlabelled object pixels (0) take the label of a neighbour they are connected to (lowest pair
    weight first), repeatedly until none is added."""
    H, W = labels.shape
    flat = labels.ravel().copy()
    todo = np.flatnonzero(obj.ravel() & (flat == 0))
    if len(todo) == 0:
        return labels
    weights, nbrs = [], []
    for axis, t in tests.items():
        dr, dc = (0, 1) if axis == 1 else (1, 0)
        w_conn = np.where(t["cut"], np.inf, t["w"]).astype(np.float32)
        weights.append(w_conn.ravel()[todo])  # the pair (p, p + e)
        nbrs.append(todo + dr * W + dc)
        weights.append(_shift(w_conn, -dr, -dc, np.float32(np.inf)).ravel()[todo])  # the pair (p - e, p)
        nbrs.append(todo - dr * W - dc)
    w = np.stack(weights, axis=1)
    nb = np.clip(np.stack(nbrs, axis=1), 0, H * W - 1)
    rows = np.arange(len(todo))
    for _ in range(H + W):
        cand = flat[nb]
        ok = (cand > 0) & np.isfinite(w) & (flat[todo] == 0)[:, None]
        if not ok.any():
            break
        k = np.argmin(np.where(ok, w, np.inf), axis=1)
        hit = ok[rows, k]
        flat[todo[hit]] = cand[rows, k][hit]
    return flat.reshape(H, W)


def _components(nodes: np.ndarray, edges_a: np.ndarray, edges_b: np.ndarray, n_nodes: int) -> np.ndarray:
    """Connected component of each node 0..n_nodes-1 of an undirected graph."""
    g = coo_matrix((np.ones(len(edges_a), dtype=np.int8), (edges_a, edges_b)), shape=(n_nodes, n_nodes))
    return connected_components(g, directed=False)[1]


def _compact(labels: np.ndarray) -> np.ndarray:
    """Labels renumbered 0..k-1 (negative ones stay -1)."""
    ok = labels >= 0
    if not ok.any():
        return np.full(labels.shape, -1, dtype=np.int64)
    present = np.bincount(labels[ok]) > 0
    new_id = np.cumsum(present) - 1
    return np.where(ok, new_id[np.maximum(labels, 0)], -1)


def _boundary_pairs(labels: np.ndarray, tests: dict[int, dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Label pairs (a, b) of every object pixel pair with two different labels >= 0, and whether it is cut."""
    la, lb, cut = [], [], []
    for axis, t in tests.items():
        dr, dc = (0, 1) if axis == 1 else (1, 0)
        lj = _shift(labels, dr, dc, -1)
        m = t["pair"] & (labels >= 0) & (lj >= 0) & (lj != labels)
        la.append(labels[m])
        lb.append(lj[m])
        cut.append(t["cut"][m])
    return np.concatenate(la), np.concatenate(lb), np.concatenate(cut)


def _merge_connected(labels: np.ndarray, tests: dict[int, dict], share: float) -> np.ndarray:
    """Merge adjacent segments whose shared boundary is more than ``share`` connected pairs."""
    n = int(labels.max()) + 1
    a, b, cut = _boundary_pairs(labels, tests)
    if len(a) == 0:
        return labels
    key = np.minimum(a, b) * n + np.maximum(a, b)
    uk, inv = np.unique(key, return_inverse=True)
    total = np.bincount(inv)
    connected = total - np.bincount(inv, weights=cut)
    join = connected > share * total
    root = _components(np.arange(n), uk[join] // n, uk[join] % n, n)
    return np.where(labels >= 0, root[np.maximum(labels, 0)], -1)


def _absorb_fragments(labels: np.ndarray, xyz: np.ndarray, min_px: int, radius: float, k: int, pixel: float) -> np.ndarray:
    """Segments under ``min_px`` pixels join the segment most of their pixels' ``k`` nearest pixels
    (3-D, within ``radius`` [m]) of larger segments belong to; those with none stay. ``pixel``: the
    pixel footprint [m]."""
    n = int(labels.max()) + 1
    if n <= 1:
        return labels
    size = np.bincount(labels[labels >= 0], minlength=n)
    big = (labels >= 0) & (size >= min_px)[np.maximum(labels, 0)]
    frag = (labels >= 0) & ~big
    if not frag.any() or not big.any():
        return labels
    # Only large-segment pixels near a fragment in the image can be near it in 3-D.
    reach = int(np.ceil(radius / (0.8 * pixel)))
    big &= ndimage.binary_dilation(frag, np.ones((3, 3), dtype=bool), iterations=reach)
    if not big.any():
        return labels
    big_lab = labels[big]
    dist, idx = cKDTree(xyz[big]).query(xyz[frag], k=k, distance_upper_bound=radius)
    dist, idx = dist.reshape(len(dist), -1), idx.reshape(len(idx), -1)
    ok = np.isfinite(dist)
    if not ok.any():
        return labels
    voter = np.broadcast_to(labels[frag][:, None], ok.shape)[ok]
    vote = big_lab[idx[ok]]
    keys, counts = np.unique(voter * n + vote, return_counts=True)
    f, t = keys // n, keys % n
    order = np.lexsort((-counts, f))  # per fragment, the most voted segment first
    f, t = f[order], t[order]
    first = np.r_[True, f[1:] != f[:-1]]
    parent = np.arange(n)
    parent[f[first]] = t[first]
    return np.where(labels >= 0, parent[np.maximum(labels, 0)], -1)


def _outline(labels: np.ndarray) -> np.ndarray:
    """Labelled pixels (H, W) bool with a 4-neighbour of another label (or none)."""
    out = np.zeros(labels.shape, dtype=bool)
    for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        out |= _shift(labels, dr, dc, -1) != labels
    return out & (labels >= 0)


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(start, start + count)`` for each (start, count)."""
    counts = np.asarray(counts, dtype=np.int64)
    if counts.sum() == 0:
        return np.zeros(0, dtype=np.int64)
    return np.repeat(np.asarray(starts) - np.r_[0, np.cumsum(counts)[:-1]], counts) + np.arange(counts.sum())


def _group_xy(segs_list, xy, start, count) -> tuple[np.ndarray, np.ndarray]:
    """The points of several groups of segments, concatenated, and the group index of each."""
    idx = _ranges(np.concatenate([start[s] for s in segs_list]), np.concatenate([count[s] for s in segs_list]))
    owner = np.concatenate([np.full(int(count[s].sum()), k) for k, s in enumerate(segs_list)])
    return xy[idx], owner


def _hull(pts: np.ndarray) -> np.ndarray | None:
    """Equations (k, 3) of the x, y convex hull of ``pts`` (inside: ``pts @ eq[:, :2].T + eq[:, 2] <= 0``)."""
    try:
        return ConvexHull(pts).equations
    except (QhullError, ValueError):  # too few points, or on a line
        return None


def _absorb_rims(parent, root, members, m_start, m_count, ga, gb, g_h, g_size, size, e_xy, e_start, e_size, p_xy,
                 p_start, rim_px, share, margin, min_px) -> None:
    """A lower group surrounded by thin higher ones that stand on its footprint (a basket's walls
    around its floor seen through the open top) joins them: each thin neighbour (mean width under
    ``rim_px`` pixels) has ``share`` of its pixels inside the lower group's hull grown by ``margin``
    [m], and ``share`` of the lower group's pixels (at least ``min_px``) lie inside the hull of those
    neighbours together. Writes ``parent`` (groups that already have one are left)."""
    g_outline = np.bincount(root, weights=e_size, minlength=len(root))
    thin = 2.0 * g_size <= rim_px * np.maximum(g_outline, 1)
    high_first = g_h[ga] >= g_h[gb]
    hi, lo = np.where(high_first, ga, gb), np.where(high_first, gb, ga)
    sel = (g_h[lo] < g_h[hi]) & thin[hi] & (g_size[lo] >= min_px)
    for L in np.unique(lo[sel]):
        if parent[L] != L:
            continue
        Hs = hi[sel & (lo == L)]
        Hs = Hs[parent[Hs] == Hs]
        if len(Hs) == 0:
            continue
        segs_l = members[m_start[L]:m_start[L] + m_count[L]]
        eq_l = _hull(e_xy[_ranges(e_start[segs_l], e_size[segs_l])])
        if eq_l is None:
            continue
        segs_h = [members[m_start[H]:m_start[H] + m_count[H]] for H in Hs]
        pts, owner = _group_xy(segs_h, p_xy, p_start, size)
        inside = np.all(pts @ eq_l[:, :2].T + eq_l[:, 2] <= margin, axis=1)
        on = np.bincount(owner, weights=inside, minlength=len(Hs)) / g_size[Hs] >= share
        if not on.any():
            continue
        rim = np.concatenate([e_xy[_ranges(e_start[s], e_size[s])] for s, ok in zip(segs_h, on) if ok])
        eq_r = _hull(rim)
        if eq_r is None:
            continue
        pts_l = p_xy[_ranges(p_start[segs_l], size[segs_l])]
        if np.mean(np.all(pts_l @ eq_r[:, :2].T + eq_r[:, 2] <= margin, axis=1)) >= share:
            parent[Hs[on]] = L


def _absorb_seen_through(labels: np.ndarray, xyz: np.ndarray, height: np.ndarray, tests: dict[int, dict],
                         min_px: int, share: float, rounds: int = 3, rim_px: float = 0.0, rim_margin: float = 0.0) -> np.ndarray:
    """A segment lower (mean height) than an adjacent one of >= ``min_px`` pixels, with ``share`` of
    its pixels inside that one's x, y convex hull, joins it; repeated ``rounds`` times on the merged
    groups (the hull of a group is the hull of its members' outlines)."""
    labels = _compact(labels)
    n = int(labels.max()) + 1
    if n <= 1:
        return labels
    m = labels >= 0
    lab = labels[m]
    size = np.bincount(lab, minlength=n)
    h_sum = np.bincount(lab, weights=height[m], minlength=n)
    a, b, _ = _boundary_pairs(labels, tests)
    if len(a) == 0:
        return labels
    key = np.unique(np.minimum(a, b) * n + np.maximum(a, b))
    a, b = key // n, key % n
    p_xy = xyz[m][:, :2][np.argsort(lab, kind="stable")]  # all pixels, grouped by segment
    p_start = np.r_[0, np.cumsum(size)[:-1]]
    edge = _outline(labels)
    e_lab = labels[edge]
    e_xy = xyz[edge][:, :2][np.argsort(e_lab, kind="stable")]  # outline pixels, grouped by segment
    e_size = np.bincount(e_lab, minlength=n)
    e_start = np.r_[0, np.cumsum(e_size)[:-1]]
    root = np.arange(n)
    for _ in range(rounds):
        g_size = np.bincount(root, weights=size, minlength=n)
        g_h = np.bincount(root, weights=h_sum, minlength=n) / np.maximum(g_size, 1)
        ga, gb = root[a], root[b]
        keep = ga != gb
        if not keep.any():
            break
        gkey = np.unique(np.minimum(ga[keep], gb[keep]) * n + np.maximum(ga[keep], gb[keep]))
        ga, gb = gkey // n, gkey % n
        high_first = g_h[ga] >= g_h[gb]  # the higher one may hold the lower one
        big, small = np.where(high_first, ga, gb), np.where(high_first, gb, ga)
        cand = (g_h[small] < g_h[big]) & (g_size[big] >= min_px)
        if not cand.any():
            break
        big, small = big[cand], small[cand]
        members = np.argsort(root, kind="stable")  # segments grouped by their group
        m_count = np.bincount(root, minlength=n)
        m_start = np.r_[0, np.cumsum(m_count)[:-1]]
        best = np.zeros(n)
        parent = np.arange(n)
        for A in np.unique(big):
            segs = members[m_start[A]:m_start[A] + m_count[A]]
            pts = e_xy[_ranges(e_start[segs], e_size[segs])]
            try:
                eq = ConvexHull(pts).equations
            except (QhullError, ValueError):  # pixels on a line: no footprint
                continue
            groups = small[big == A]
            segs_b = [members[m_start[B]:m_start[B] + m_count[B]] for B in groups]
            owner = np.concatenate([np.full(size[sb].sum(), k) for k, sb in enumerate(segs_b)])
            idx = _ranges(np.concatenate([p_start[sb] for sb in segs_b]), np.concatenate([size[sb] for sb in segs_b]))
            inside = np.all(p_xy[idx] @ eq[:, :2].T + eq[:, 2] <= 0.0, axis=1)
            frac = np.bincount(owner, weights=inside, minlength=len(groups)) / g_size[groups]
            better = (frac >= share) & (frac > best[groups])
            best[groups[better]] = frac[better]
            parent[groups[better]] = A
        if rim_px > 0:
            _absorb_rims(parent, root, members, m_start, m_count, ga, gb, g_h, g_size, size, e_xy, e_start, e_size,
                         p_xy, p_start, rim_px, share, rim_margin, min_px)
        if np.array_equal(parent, np.arange(n)):
            break
        for _ in range(n):  # a group absorbed by one that is absorbed in turn: follow to the end
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt
        root = parent[root]
    return np.where(m, root[np.maximum(labels, 0)], -1)


def segment_image(xyz: np.ndarray, obj: np.ndarray, height: np.ndarray, T_world_camera: np.ndarray, K: np.ndarray,
                  cfg) -> tuple[np.ndarray, dict[int, dict]]:
    """Segment labels (H, W) int (-1 off the objects, 0.. segments) of the object pixels ``obj`` of a
    world XYZ image (steps 2-5 of the module doc), and the pair tests per axis."""
    T = np.asarray(T_world_camera, dtype=np.float64)
    depth = ((xyz - T[:3, 3]) @ T[:3, 2]).astype(np.float32)
    depth = np.where(obj, depth, np.float32(1.0))
    q = np.where(obj, 1.0 / depth, 0.0).astype(np.float32)
    d_med = float(np.median(depth[obj])) if obj.any() else 1.0
    pixel = d_med / float(0.5 * (K[0, 0] + K[1, 1]))  # [m] footprint of a pixel at the objects' depth
    lever_px = max(1, int(round(cfg.lever_length / pixel)))
    q = _smooth(q, obj, np.float32(cfg.smoothing_range / d_med**2))
    tests = {}
    for axis in _AXES:
        dr, dc = (0, 1) if axis == 1 else (1, 0)
        with np.errstate(invalid="ignore"):
            step = np.linalg.norm(_shift(xyz, dr, dc, np.float32(np.nan)) - xyz, axis=-1)
        step = np.where(obj & _shift(obj, dr, dc, False), step, np.inf).astype(np.float32)
        tests[axis] = pair_tests(q, obj, step, depth, float(K[0, 0] if axis == 1 else K[1, 1]), axis, cfg, lever_px)
    boundary = np.zeros_like(obj)
    for axis, t in tests.items():
        dr, dc = (0, 1) if axis == 1 else (1, 0)
        weak = t["pair"] & (t["w"] >= cfg.seed_margin)
        boundary |= weak | _shift(weak, -dr, -dc, False)
    seeds, _ = ndimage.label(obj & ~boundary)
    labels = _grow(seeds, obj, tests)
    left = obj & (labels == 0)
    if left.any():  # pixels no seed reaches: components of their own
        H, W = obj.shape
        idx = np.flatnonzero(left.ravel())
        pos = np.full(H * W, -1)
        pos[idx] = np.arange(len(idx))
        ea, eb = [], []
        for axis, t in tests.items():
            dr, dc = (0, 1) if axis == 1 else (1, 0)
            m = (t["pair"] & ~t["cut"] & left & _shift(left, dr, dc, False)).ravel()
            i = np.flatnonzero(m)
            ea.append(pos[i])
            eb.append(pos[i + dr * W + dc])
        comp = _components(np.arange(len(idx)), np.concatenate(ea), np.concatenate(eb), len(idx))
        labels.ravel()[idx] = labels.max() + 1 + comp
    labels = np.where(obj, labels - 1, -1)  # seeds start at 1
    labels = _compact(_merge_connected(labels, tests, cfg.merge_connected))
    labels = _compact(_absorb_fragments(labels, xyz, int(round(cfg.fragment_area / pixel**2)), cfg.fragment_radius,
                                        cfg.fragment_neighbours, pixel))
    labels = _absorb_seen_through(labels, xyz, height, tests, int(round(cfg.contain_min_area / pixel**2)), cfg.contain_share,
                                  rim_px=cfg.rim_width / pixel, rim_margin=cfg.rim_margin)
    return _compact(labels), tests


def depth_edge_segmentation(points: np.ndarray, xyz_image: np.ndarray, T_world_camera: np.ndarray, K: np.ndarray,
                            cloud_pixel: np.ndarray, cfg: SegmentationConfig) -> Segmentation:
    """Instances of the cloud ``points`` (N, 3) world [m] from the organized XYZ image they were drawn
    from (``xyz_image`` (H, W, 3) world [m], NaN where invalid; ``cloud_pixel`` (N, 2) row, col of
    each point; the camera's ``K`` and ``T_world_camera``). ``cfg``: ``proposals.segmentation``
    (``table_distance``, ``table_fit_window``, ``min_cluster_points``, ``image_voxel`` and the
    ``depth_edges`` section). See the module doc.
    """
    e = cfg.depth_edges
    pts = np.asarray(points, dtype=float)
    pix = np.asarray(cloud_pixel, dtype=np.int64)
    xyz_full = np.asarray(xyz_image, dtype=np.float32)
    if pix.shape != (len(pts), 2):
        raise ValueError(f"cloud_pixel must be N x 2 (row, col) for {len(pts)} points, got shape {pix.shape}")
    n, c = fit_table_plane(pts, cfg.table_fit_window)
    labels = np.full(len(pts), TABLE, dtype=np.int64)
    pixel_labels = np.full(xyz_full.shape[:2], TABLE, dtype=np.int64)
    if len(pts) == 0:
        return Segmentation((), labels, n, c, "depth_edges", pixel_labels=pixel_labels)
    margin = 2.0 * cfg.image_voxel
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    # The cloud was drawn from the table volume: only its pixels' box can hold object pixels.
    H, W = xyz_full.shape[:2]
    b0, b1 = max(int(pix[:, 0].min()) - 2, 0), min(int(pix[:, 0].max()) + 3, H)
    b2, b3 = max(int(pix[:, 1].min()) - 2, 0), min(int(pix[:, 1].max()) + 3, W)
    obj_box, height_box = object_mask(xyz_full[b0:b1, b2:b3], lo.astype(np.float32), hi.astype(np.float32),
                                      n.astype(np.float32), np.float32(c), cfg.table_distance, e.low_height)
    if not obj_box.any():
        return Segmentation((), labels, n, c, "depth_edges", pixel_labels=pixel_labels)
    rows, cols = np.nonzero(obj_box)
    r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    obj, height = obj_box[r0:r1, c0:c1], height_box[r0:r1, c0:c1]
    r0, r1, c0, c1 = r0 + b0, r1 + b0, c0 + b2, c1 + b2
    crop = (slice(r0, r1), slice(c0, c1))
    xyz = xyz_full[crop]
    seg, _ = segment_image(xyz, obj, height, T_world_camera, K, e)
    # Cloud points take their pixel's segment; instances need min_cluster_points of them.
    inside = (pix[:, 0] >= r0) & (pix[:, 0] < r1) & (pix[:, 1] >= c0) & (pix[:, 1] < c1)
    point_seg = np.full(len(pts), -1, dtype=np.int64)
    point_seg[inside] = seg[pix[inside, 0] - r0, pix[inside, 1] - c0]
    n_seg = int(seg.max()) + 1
    counts = np.bincount(point_seg[point_seg >= 0], minlength=n_seg)
    first = np.full(n_seg, len(pts))
    np.minimum.at(first, point_seg[point_seg >= 0], np.flatnonzero(point_seg >= 0))
    is_inst = counts >= cfg.min_cluster_points
    rank = np.full(n_seg, NOISE, dtype=np.int64)
    order = np.flatnonzero(is_inst)
    order = order[np.lexsort((first[order], -counts[order]))]
    rank[order] = np.arange(len(order))  # ids by decreasing size
    on_obj = point_seg >= 0
    labels[on_obj] = rank[point_seg[on_obj]]
    # Cloud points off the object pixels are table (below table_distance, or a low component).
    img_lab = np.where(seg >= 0, rank[np.maximum(seg, 0)], TABLE)
    pixel_labels[crop] = img_lab
    m = seg >= 0
    dense, dense_lab, _ = voxel_downsample(xyz[m].astype(float), cfg.image_voxel, img_lab[m])
    return Segmentation(_instances(pts, labels), labels, n, c, "depth_edges", dense, dense_lab, pixel_labels)
