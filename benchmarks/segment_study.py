"""Elements per segment of the shear curves: the convergence study of docs/nonlinear.md (issue 19).

One curve per call, saved as ``OUT/s_{L/l_c}_{lambda/L}_{box}_{seed}_{K}.npz``::

    OMP_NUM_THREADS=1 python benchmarks/segment_study.py run 15 0.191 2.5 1 4 -o study
    OMP_NUM_THREADS=1 python benchmarks/segment_study.py run 15 0.191 2.5 1 auto -o study

(``K`` an integer or ``auto``; 12 geometric steps from 1e-3 to 0.3.)  The
element before issue 19 is run from a checkout of that commit (ea3c0b0, no
``segment_elements``)::

    PYTHONPATH=/path/to/ea3c0b0 python benchmarks/segment_study.py run 15 0.191 2.5 1 old -o study

and the table of every point with an 8-element reference (or, where the 8-element
curve was not run, against 4 elements, marked "vs 4")::

    python benchmarks/segment_study.py table -o study

or, for the points with 4, 8 and 16 elements, every curve against the limit
extrapolated from those three (:func:`limit`)::

    python benchmarks/segment_study.py limit -o study

Where curves of different element counts follow different buckling patterns
(docs/nonlinear.md, "One limit per buckling pattern"): ``run ... --states``
keeps the converged dofs per strain (``x_*.npz``); ``compare`` prints the
differences per quantity and strain, ``branches`` the bowed segments of each
curve and the segments bowed differently (``--cross A B``: A's states
minimised on B's elements), ``fixed`` one curve's states minimised on other
element counts (the discretisation error on one pattern, or with ``--spread``
the spread between patterns on one count), ``ensemble`` seed means::

    python benchmarks/segment_study.py fixed 20.0_0.412_2.2_1 --source 16 --K 6 12 24 --on auto -o study
    python benchmarks/segment_study.py ensemble 20.0_0.412_2.2 auto --against 16 --seeds 1 2 3 -o study
"""

import argparse
import glob
import os
import time

import numpy as np

STRAINS = dict(strain_max=0.3, steps=12, spacing="log", log_from=1e-3)
ORDER = ("old", "1", "2", "3", "4", "6", "auto", "8", "12", "16")


def _capture():
    """Patch :mod:`femnet.nonlinear.shear` (this process only) to keep what a curve
    passes through: the :class:`~femnet.nonlinear.segments.Subdivision` of the run,
    the converged dofs at every target strain, and the failed Newton tries (step
    halvings) per target.  Returns the dict they are collected in."""
    import femnet.nonlinear.newton as newton_mod
    import femnet.nonlinear.shear as shear_mod
    from femnet.nonlinear.refine import Refiner
    got = {"x": [], "counts": [], "failed": []}

    class Recording(Refiner):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            got["adaptive"] = self

    inner = newton_mod.newton

    def counted(frame, x, lam, opts, tangent):
        try:
            return inner(frame, x, lam, opts, tangent)
        except newton_mod.NewtonFailed:
            got["failed"].append(float(lam))
            raise

    solve_path = shear_mod.solve_path

    def recording_path(frame, loads, options=None, x0=None, callback=None, adapt=None, resolve=None):
        def cb(k, x, lam, st, tangent=None):
            got["x"].append(np.array(x))
            got["counts"].append(got["adaptive"].sub.counts.copy())
            return callback(k, x, lam, st, tangent)
        return solve_path(frame, loads, options, x0, cb, adapt, resolve)

    shear_mod.Refiner, shear_mod.solve_path, newton_mod.newton = Recording, recording_path, counted
    return got


def run(args):
    from femnet.nonlinear.shear import shear_run, strain_steps
    strains = strain_steps(**STRAINS)
    kw = {} if args.K == "old" else {"segment_elements": args.K if args.K == "auto" else int(args.K)}
    got = _capture() if args.states else None
    t = time.process_time()
    r = shear_run(args.L_over_lc, (args.box, args.box), args.seed, strains, lam=args.lam, **kw)
    cpu = time.process_time() - t
    if got is not None:
        # the converged dofs per strain (rows: strains[1:], zero-padded to the largest
        # subdivision: ``n_dof`` per row) and the element counts per strain (the tension
        # refinement changes them along the path), for ``branches`` and ``fixed``; the
        # strains of the failed Newton tries (one per step halving)
        os.makedirs(args.out, exist_ok=True)
        n = np.array([len(x) for x in got["x"]])
        X = np.zeros((len(n), n.max()))
        for k, x in enumerate(got["x"]):
            X[k, :n[k]] = x
        np.savez(os.path.join(args.out, f"x_{args.L_over_lc}_{args.lam}_{args.box}_{args.seed}_{args.K}.npz"),
                 x=X, n_dof=n, counts=np.array(got["counts"]), failed=np.array(got["failed"]), strain=strains)
    os.makedirs(args.out, exist_ok=True)
    out = os.path.join(args.out, f"s_{args.L_over_lc}_{args.lam}_{args.box}_{args.seed}_{args.K}.npz")
    np.savez(out, strain=strains, cpu=cpu, n_dof=r.n_dof, status=r.status, reason=r.reason,
             its=r.iterations if r.iterations is not None else [], **r.values)
    print(out, r.status, r.n_dof, f"cpu {cpu:.1f} s", r.reason[:80], flush=True)


def table(args):
    from femnet.bench.nonlinear import QUANTITIES, curve_errors
    print("| L/l_c | lambda/L | box | elements | dofs | CPU s | / old 1-element | "
          + " | ".join(QUANTITIES) + " |")
    print("|---" * (7 + len(QUANTITIES)) + "|")
    ratios = {}
    stems = sorted({f.rsplit("_", 1)[0] for f in glob.glob(os.path.join(args.out, "s_*_*.npz"))})
    for stem in stems:
        ref_tag = "8" if os.path.exists(stem + "_8.npz") else "4"
        if not os.path.exists(f"{stem}_{ref_tag}.npz"):
            continue
        _, lc, lam, box, seed = os.path.basename(stem).split("_")
        ref = np.load(f"{stem}_{ref_tag}.npz")
        if str(ref["status"]) != "ok":            # no reference: the statuses only
            for tag in ORDER:
                if os.path.exists(f"{stem}_{tag}.npz"):
                    d = np.load(f"{stem}_{tag}.npz")
                    print(f"| {lc} | {lam} | {box} | {tag} | {int(d['n_dof'])} | | | {d['status']}"
                          f"{': ' + str(d['reason'])[:70] if str(d['status']) != 'ok' else ''} |")
            continue
        t_old = float(np.load(stem + "_old.npz")["cpu"]) if os.path.exists(stem + "_old.npz") else np.nan
        for tag in ORDER:
            if not os.path.exists(f"{stem}_{tag}.npz"):
                continue
            d = np.load(f"{stem}_{tag}.npz")
            name = "1 (before: string element)" if tag == "old" else tag
            if ref_tag != "8":
                name += f" (vs {ref_tag})"
            if str(d["status"]) != "ok":
                print(f"| {lc} | {lam} | {box} | {name} | | | | {d['status']}: {str(d['reason'])[:60]} |")
                continue
            e = curve_errors(d, ref, ref["strain"])
            ratios.setdefault(tag, []).append(float(d["cpu"]) / t_old)
            print(f"| {lc} | {lam} | {box} | {name} | {int(d['n_dof'])} | {float(d['cpu']):.1f} | "
                  f"{float(d['cpu']) / t_old:.2f} | " + " | ".join(f"{100 * e[k]:.2f}" for k in QUANTITIES) + " |")
    print("\nmedian CPU over the old one-element curve: "
          + ", ".join(f"{k} {np.median(v):.2f}" for k, v in ratios.items()))


def limit(curves):
    """Richardson limit of each quantity of the curves with 4, 8 and 16 elements
    (``curves[K]``: dicts of per-strain arrays): per strain, the observed rate ``p =
    log2(|q4 - q8| / |q8 - q16|)``, clipped to [1, 4] (4 where the differences
    vanish), and ``q16 + (q16 - q8) / (2^p - 1)``.  Returns ``(limit, rates)``, dicts
    by quantity."""
    from femnet.bench.nonlinear import QUANTITIES
    out, rates = {}, {}
    for k in QUANTITIES:
        a, b, c = (np.asarray(curves[K][k], float) for K in ("4", "8", "16"))
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.log2(np.abs(a - b) / np.abs(b - c))
        rates[k] = p
        p = np.clip(np.nan_to_num(p, nan=4.0, posinf=4.0, neginf=1.0), 1.0, 4.0)
        out[k] = c + (c - b) / (2.0 ** p - 1.0)
    return out, rates


def limit_table(args):
    from femnet.bench.nonlinear import QUANTITIES, curve_errors
    stems = sorted({f.rsplit("_", 1)[0] for f in glob.glob(os.path.join(args.out, "s_*_16.npz"))})
    for stem in stems:
        if not all(os.path.exists(f"{stem}_{K}.npz") for K in ("4", "8")):
            continue
        tags = {f.rsplit("_", 1)[1][:-4] for f in glob.glob(f"{stem}_*.npz")}
        tags = [t for t in ORDER if t in tags] + sorted(tags - set(ORDER))     # e.g. other auto runs
        curves = {tag: np.load(f"{stem}_{tag}.npz") for tag in tags}
        lim, rates = limit(curves)
        g = curves["16"]["strain"]
        print(f"\n{os.path.basename(stem)}: observed rates 4/8/16 per strain")
        for k in QUANTITIES:
            print(f"  {k}: " + " ".join(f"{v:.1f}" for v in rates[k][1:]))
        print("| elements | dofs | CPU s | " + " | ".join(QUANTITIES) + " |")
        print("|---" * (3 + len(QUANTITIES)) + "|")
        for tag, d in curves.items():
            if str(d["status"]) != "ok":
                continue
            e = curve_errors(d, lim, g)
            print(f"| {tag} | {int(d['n_dof'])} | {float(d['cpu']):.1f} | "
                  + " | ".join(f"{100 * e[k]:.2f}" for k in QUANTITIES) + " |")


def compare(args):
    """Successive refinements per quantity and strain: ``(q_K - q_K') / q_K'`` in
    percent for each listed pair, and (``--against``) every curve against one."""
    from femnet.bench.nonlinear import QUANTITIES, relative_differences
    stem = os.path.join(args.out, f"s_{args.stem}")
    curves = {t: np.load(f"{stem}_{t}.npz") for t in args.tags + ([args.against] if args.against else [])}
    g = curves[args.tags[0]]["strain"]
    print("strain: " + " ".join(f"{v:.4f}" for v in g[1:]))
    pairs = [(a, args.against) for a in args.tags if a != args.against] if args.against \
        else list(zip(args.tags[:-1], args.tags[1:]))
    for k in QUANTITIES:
        print(f"{k} (percent)")
        for a, b in pairs:
            r = relative_differences(curves[a], curves[b], g)[k]
            print(f"  {a:>5} - {b:<5}" + " ".join(f"{100 * v:7.2f}" for v in r))


def ensemble(args):
    """Seed means of each quantity per strain for the curves ``tags`` of the networks
    ``stem_seed`` (``seed`` in ``--seeds``), each against ``--against``: the relative
    difference of the means, the mean and standard error over the seeds of the
    per-network relative differences (paired), and the network-to-network standard
    error of the reference mean (std / sqrt(n) over the mean), in percent."""
    from femnet.bench.nonlinear import QUANTITIES, relative_differences
    stem = os.path.join(args.out, f"s_{args.stem}")
    ref = args.against
    tags = [t for t in args.tags if t != ref]
    c = {(t, s): np.load(f"{stem}_{s}_{t}.npz") for t in tags + [ref] for s in args.seeds}
    bad = [f"{t} seed {s}" for (t, s), d in c.items() if str(d["status"]) != "ok"]
    if bad:
        print("not ok (left out of nothing: the means need every curve): " + ", ".join(bad))
        return
    g = c[(ref, args.seeds[0])]["strain"]
    n = len(args.seeds)
    print(f"seeds {args.seeds}; strain: " + " ".join(f"{v:.4f}" for v in g[1:]))
    for k in QUANTITIES:
        R = np.array([c[(ref, s)][k][1:] for s in args.seeds])
        mean_ref = R.mean(0)
        se_ref = R.std(0, ddof=1) / np.sqrt(n)
        scale = np.abs(mean_ref)
        if k == "normal_stress":
            scale = np.maximum(scale, 0.1 * g[1:] * np.abs(np.mean([c[(ref, s)]["stress"][1:] for s in args.seeds], 0)))
        print(f"{k} (percent)")
        print(f"  {'se of the ' + ref + ' mean':<26}" + " ".join(f"{100 * v:7.2f}" for v in se_ref / scale))
        for t in tags:
            A = np.array([c[(t, s)][k][1:] for s in args.seeds])
            rel = np.array([relative_differences(c[(t, s)], c[(ref, s)], g)[k] for s in args.seeds])
            print(f"  {'mean ' + t + ' - ' + ref:<26}" + " ".join(f"{100 * v:7.2f}" for v in (A.mean(0) - mean_ref) / scale))
            print(f"  {'paired ' + t + ' - ' + ref + ' mean':<26}" + " ".join(f"{100 * v:7.2f}" for v in rel.mean(0)))
            print(f"  {'  its se':<26}" + " ".join(f"{100 * v:7.2f}" for v in rel.std(0, ddof=1) / np.sqrt(n)))


def _frame0(stem):
    """The one-element-per-segment shear frame of the network of ``stem``
    (``L/l_c_lambda/L_box_seed``), as :func:`femnet.nonlinear.shear.shear_run` builds it."""
    from femnet.bulk.ensemble import BULK_MIN_SEGMENT
    from femnet.network.periodic import make_periodic_network
    from femnet.nonlinear.shear import shear_frame
    lc, lam, box, seed = stem.split("_")
    net = make_periodic_network(float(lc), (float(box), float(box)), int(seed), lam=float(lam),
                                min_segment=BULK_MIN_SEGMENT, wrap="both")
    return shear_frame(net)[0], float(box) ** 2


def _states(frame0, path):
    """The curve of a ``run --states`` file on ``frame0``: per strain the
    :class:`~femnet.nonlinear.segments.Subdivision` and the converged dofs, the
    strains, the failed tries (files of one subdivision for the whole curve, as
    written before the tension refinement, read too)."""
    from femnet.nonlinear.segments import subdivide
    d = np.load(path)
    g, X = d["strain"][1:], d["x"]
    counts = d["counts"] if d["counts"].ndim == 2 else np.tile(d["counts"], (len(g), 1))
    n = d["n_dof"] if "n_dof" in d else np.full(len(g), X.shape[1])
    cache, subs = {}, []
    for c in counts:
        key = c.tobytes()
        if key not in cache:
            cache[key] = subdivide(frame0, c)
        subs.append(cache[key])
    return subs, [X[k, :n[k]] for k in range(len(g))], g, d["failed"]


def _shape(sub, mid, x, lam):
    """Per original segment at the state ``(x, lam)`` of ``sub``: the bow (lateral
    offset of the segment's midpoint from its chord over the chord length, signed;
    ``mid`` a 2-element :class:`Subdivision` the state is mapped onto), the axial
    force over the pinned Euler load (compression > 0), and the largest element end
    rotation against its chord."""
    from femnet.nonlinear.segments import force_ratio, map_state
    st = sub.frame.state(x, lam)
    st2 = mid.frame.state(map_state(sub, mid, x, lam), lam)
    v1, v2 = st2.v[mid.first], st2.v[mid.last]
    c = v1 + v2
    bow = (c[:, 0] * (v1 - v2)[:, 1] - c[:, 1] * (v1 - v2)[:, 0]) / 2 / np.einsum("ij,ij->i", c, c)
    rot = np.zeros(len(sub.counts))
    np.maximum.at(rot, sub.parent, np.maximum(np.abs(st.ta), np.abs(st.tb)))
    return bow, force_ratio(sub, st), rot, st


def _observables(frame, st, area, modulus=False):
    from femnet.nonlinear.shear import tangent_modulus
    fe = frame.element_forces(st)
    s, b, _ = frame.energies(st)
    W = float(s.sum() + b.sum())
    out = dict(stress=float(np.einsum("ei,ei->", fe, frame.d0)) / area, energy=W / area,
               normal_stress=float(fe[:, 4] @ st.v[:, 1]) / area, sfrac=float(s.sum()) / W)
    if modulus:
        out["modulus"] = tangent_modulus(frame, st)[0] / area
    return out


def branches(args):
    """Which segments are buckled, and how, in the curves of different element
    counts (the ``x_*.npz`` of ``run --states``): per strain, for each pair, the
    segments bowed (|bow| > ``--bow``) in one and straight in the other, bowed to
    opposite sides, and the largest bow difference; the segments in compression
    beyond their pinned Euler load; the step halvings.  With ``--cross A B`` the
    state of ``A`` at each strain in ``--at`` is mapped onto the subdivision of
    ``B`` and re-converged there (the minimisation of ``B``'s functional from
    ``A``'s buckling pattern): its energy and observables against ``B``'s own
    state at that strain (a lower energy: a minimum ``B``'s path missed)."""
    from dataclasses import replace
    from femnet.nonlinear.newton import Tangent, newton
    from femnet.nonlinear.segments import subdivide
    from femnet.nonlinear.shear import SHEAR_OPTIONS
    frame0, area = _frame0(args.stem)
    mid = subdivide(frame0, np.full(len(frame0.l0), 2))
    base = os.path.join(args.out, f"x_{args.stem}")
    runs, shapes = {}, {}
    for t in args.tags:
        subs, xs, g, failed = _states(frame0, f"{base}_{t}.npz")
        runs[t] = (subs, xs, g, failed)
        shapes[t] = [_shape(subs[k], mid, xs[k], g[k])[:3] for k in range(len(g))]
    g = runs[args.tags[0]][2]
    print(f"{len(frame0.l0)} segments; bowed: |bow| > {args.bow} of the chord")
    for t in args.tags:
        fails = runs[t][3]
        steps = np.searchsorted(g, fails) if len(fails) else []
        print(f"{t}: failed Newton tries (halvings) per strain step: "
              + str(np.bincount(steps, minlength=len(g)).tolist() if len(fails) else "none"))
        print("  strain  bowed  over_P_E  rot99  rotmax")
        for k, (bow, ratio, rot) in enumerate(shapes[t]):
            print(f"  {g[k]:.4f} {int((np.abs(bow) > args.bow).sum()):6d} {int((ratio > 1).sum()):8d} "
                  f"{np.percentile(rot, 99):.3f} {rot.max():.3f}")
    for a, b in zip(args.tags[:-1], args.tags[1:]):
        print(f"{a} vs {b}: strain, bowed in one only, opposite bows, max |bow difference|, "
              f"segments with |bow difference| > {args.bow}")
        for k in range(len(g)):
            ba, bb = shapes[a][k][0], shapes[b][k][0]
            ia, ib = np.abs(ba) > args.bow, np.abs(bb) > args.bow
            d = np.abs(ba - bb)
            print(f"  {g[k]:.4f} {int((ia ^ ib).sum()):5d} {int((ia & ib & (ba * bb < 0)).sum()):5d} "
                  f"{d.max():.4f} {int((d > args.bow).sum()):5d}")
    if args.cross:
        a, b = args.cross
        from femnet.nonlinear.segments import map_state
        for k in [int(np.argmin(np.abs(g - v))) for v in args.at]:
            sa, xa, sb, xb = runs[a][0][k], runs[a][1], runs[b][0][k], runs[b][1]
            t = time.process_time()
            y = map_state(sa, sb, xa[k], g[k])
            try:
                opts = SHEAR_OPTIONS if args.tol_force is None else replace(SHEAR_OPTIONS, tol_force=args.tol_force)
                y, st, info = newton(sb.frame, y, g[k], opts, Tangent(sb.frame, opts))
            except Exception as exc:                       # noqa: BLE001 - reported, not hidden
                print(f"  {a} -> {b} at {g[k]:.4f}: not converged ({str(exc)[:80]})")
                continue
            own = sb.frame.state(xb[k], g[k])
            ea, eb = sb.frame.energy(y, g[k], st)[0], sb.frame.energy(xb[k], g[k], own)[0]
            oa, ob = _observables(sb.frame, st, area, True), _observables(sb.frame, own, area, True)
            o_a = _observables(sa.frame, sa.frame.state(xa[k], g[k]), area, True)
            print(f"  {a} -> {b} at {g[k]:.4f}, against {a}'s own state (same pattern, other elements): "
                  + ", ".join(f"{q} {100 * (oa[q] - o_a[q]) / abs(o_a[q]):+.2f} %" for q in oa))
            bow_y = _shape(sb, mid, y, g[k])[0]
            print(f"  {a} -> {b} at {g[k]:.4f}: {info['iterations']} iterations, {time.process_time() - t:.0f} s; "
                  f"energy (W_cross - W_{b}) / W_{b} = {(ea - eb) / eb:+.3e}; "
                  + ", ".join(f"{q} {100 * (oa[q] - ob[q]) / abs(ob[q]):+.2f} %" for q in oa)
                  + f"; segments with |bow - bow_{a}| > {args.bow}: "
                  f"{int((np.abs(bow_y - shapes[a][k][0]) > args.bow).sum())}, "
                  f"|bow - bow_{b}| > {args.bow}: {int((np.abs(bow_y - shapes[b][k][0]) > args.bow).sum())}",
                  flush=True)


def _reconverge(src, x, lam, dst, opts):
    """The state ``(x, lam)`` of the :class:`Subdivision` ``src`` mapped onto ``dst``
    (:func:`~femnet.nonlinear.segments.map_state`) and minimised there; ``(x, state)``."""
    from femnet.nonlinear.newton import Tangent, newton
    from femnet.nonlinear.segments import map_state
    y, st, _ = newton(dst.frame, map_state(src, dst, x, lam), lam, opts, Tangent(dst.frame, opts))
    return y, st


def fixed(args):
    """The discretisation error on one buckling pattern, and the spread between patterns.

    Each strain's state of the curve ``--source`` (a ``run --states`` file) is mapped
    onto ``K`` elements per segment for every ``K`` in ``--K`` and re-converged there
    (the same branch: the bows are compared), and onto the subdivision of every tag
    in ``--on`` (e.g. ``auto``, from its file).  Printed per quantity and strain: every
    ``K`` against the Richardson limit of the doubling triple ``--triple`` (rate ``p =
    log2(|q_a - q_b| / |q_b - q_c|)`` clipped to [1, 4]) and the rate.  With
    ``--spread K``: the states of every tag in ``--sources`` re-converged on ``K``
    elements, the largest minus the smallest observable over those patterns, in
    percent of the mean (one discretisation, several branches)."""
    from dataclasses import replace
    from femnet.bench.nonlinear import QUANTITIES
    from femnet.nonlinear.segments import segment_counts, subdivide
    from femnet.nonlinear.shear import SHEAR_OPTIONS
    opts = SHEAR_OPTIONS if args.tol_force is None else replace(SHEAR_OPTIONS, tol_force=args.tol_force)
    frame0, area = _frame0(args.stem)
    mid = subdivide(frame0, np.full(len(frame0.l0), 2))
    base = os.path.join(args.out, f"x_{args.stem}")

    def load(tag):
        return _states(frame0, f"{base}_{tag}.npz")[:3]

    rates = []

    def target(t, k=None):
        """The subdivision of tag ``t``: ``K`` elements per segment, a file's (``auto``),
        or a trial rule (not in the library): ``A*K`` the segments ``A`` splits in
        ``K`` elements; ``A+K@N<x>`` the counts of ``A`` with ``K``
        on the segments that the source's state at strain ``k`` has in tension beyond
        ``x`` pinned Euler loads (an oracle: where the error sits; ``A+K@C<x>`` the
        same in compression); ``A+K@T<g>``
        ``K`` on the segments ``A`` splits whose linear tension rate (the gamma = 0
        modulus solve, as ``auto``'s presplit) reaches 2 Euler loads at strain ``g``."""
        if "*" in t:                    # A*K: the segments A splits, in K elements
            from femnet.nonlinear.segments import max_elements
            a, K = t.split("*")
            counts = target(a, k).counts
            return subdivide(frame0, np.minimum(np.where(counts > 1, int(K), 1), max_elements(frame0)))
        if "+" in t:
            from femnet.nonlinear.segments import force_ratio, force_ratio_scale, max_elements
            a, rest = t.split("+")
            K, rule = rest.split("@")
            counts = target(a, k).counts
            if rule[0] in "NC":
                subs_, xs_, _ = load(args.source)
                ratio = force_ratio(subs_[k], subs_[k].frame.state(xs_[k], g[k]))
                hit = (-ratio if rule[0] == "N" else ratio) >= float(rule[1:])
            else:
                if not rates:
                    from femnet.nonlinear.shear import tangent_modulus
                    one = subdivide(frame0, np.ones(len(frame0.l0), np.int64))
                    r = tangent_modulus(one.frame, one.frame.state(np.zeros(one.frame.n_dof), 0.0))[2]
                    rates.append(r / force_ratio_scale(one))
                hit = (counts > 1) & (rates[0] * float(rule[1:]) >= 2)
            return subdivide(frame0, np.minimum(np.where(hit, int(K), counts), max_elements(frame0)))
        # a file's subdivision at strain k (the last one without k)
        return subdivide(frame0, load(t)[0][-1 if k is None else k].counts if not t.isdigit()
                         else segment_counts(frame0, int(t)))

    g = load(args.sources[0] if args.spread else args.source)[2]
    ks = [int(np.argmin(np.abs(g - v))) for v in args.at] if args.at else range(len(g))
    if args.spread:
        dst = target(args.spread)
        print(f"spread over the patterns of {args.sources} on {args.spread} elements (percent of the mean), "
              f"and the largest energy difference (relative)")
        for k in ks:
            obs, W = [], []
            for t in args.sources:
                src, x, _ = load(t)
                y, st = _reconverge(src[k], x[k], g[k], dst, opts)
                obs.append(_observables(dst.frame, st, area, True))
                W.append(dst.frame.energy(y, g[k], st)[0])
            line = ", ".join(f"{q} {100 * np.ptp([o[q] for o in obs]) / abs(np.mean([o[q] for o in obs])):.2f}"
                             for q in QUANTITIES)
            print(f"  {g[k]:.4f}: {line}; energy {np.ptp(W) / np.mean(W):.1e} (lowest: "
                  f"{args.sources[int(np.argmin(W))]})", flush=True)
        return
    src, xs, _ = load(args.source)
    bow_src = None
    tags = [str(K) for K in args.K] + list(args.on)
    vals = {t: {q: np.full(len(g), np.nan) for q in QUANTITIES} for t in tags}
    moved = {t: np.zeros(len(g), int) for t in tags}
    dofs = {t: np.zeros(len(g), int) for t in tags}
    for k in ks:
        bow_src = _shape(src[k], mid, xs[k], g[k])[0]
        for t in tags:
            dst = target(t, k)
            y, st = _reconverge(src[k], xs[k], g[k], dst, opts)
            for q, v in _observables(dst.frame, st, area, True).items():
                vals[t][q][k] = v
            moved[t][k] = int((np.abs(_shape(dst, mid, y, g[k])[0] - bow_src) > args.bow).sum())
            dofs[t][k] = dst.frame.n_dof
        print(f"  {g[k]:.4f} done; segments whose bow moved by more than {args.bow} from {args.source}'s: "
              + ", ".join(f"{t} {moved[t][k]}" for t in tags), flush=True)
    print("dofs (largest over the strains): " + ", ".join(f"{t} {dofs[t].max()}" for t in tags))
    a, b, c = args.triple
    print(f"\non the pattern of {args.source}: every count against the limit of {a}/{b}/{c} (percent)")
    print("strain: " + " ".join(f"{g[k]:.4f}" for k in ks))
    for q in QUANTITIES:
        qa, qb, qc = (vals[t][q] for t in (a, b, c))
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.log2(np.abs(qa - qb) / np.abs(qb - qc))
        lim = qc + (qc - qb) / (2.0 ** np.clip(np.nan_to_num(p, nan=4.0, posinf=4.0, neginf=1.0), 1, 4) - 1)
        print(f"{q}: rate " + " ".join(f"{p[k]:.1f}" for k in ks))
        for t in tags:
            scale = np.abs(lim)
            if q == "normal_stress":
                scale = np.maximum(scale, 0.1 * g * np.abs(vals[c]["stress"]))
            r = (vals[t][q] - lim) / scale
            print(f"  {t:>5}" + " ".join(f"{100 * r[k]:7.2f}" for k in ks))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("L_over_lc", type=float)
    r.add_argument("lam", type=float)
    r.add_argument("box", type=float)
    r.add_argument("seed", type=int)
    r.add_argument("K", help="elements per segment, auto, or old (with the ea3c0b0 checkout)")
    r.add_argument("-o", "--out", default="study")
    r.add_argument("--states", action="store_true",
                   help="also save the converged dofs per strain (x_*.npz, for branches)")
    for name in ("table", "limit"):
        sub.add_parser(name).add_argument("-o", "--out", default="study")
    c = sub.add_parser("compare", help="successive refinements per quantity and strain")
    c.add_argument("stem", help="L/l_c_lambda/L_box_seed as in the file names, e.g. 20.0_0.412_2.2_1")
    c.add_argument("tags", nargs="+", help="element counts (file tags), coarse to fine")
    c.add_argument("--against", help="every tag against this one instead of successive pairs")
    c.add_argument("-o", "--out", default="study")
    e = sub.add_parser("ensemble", help="seed means of curves against a reference count")
    e.add_argument("stem", help="L/l_c_lambda/L_box without the seed, e.g. 20.0_0.412_2.2")
    e.add_argument("tags", nargs="+")
    e.add_argument("--against", required=True)
    e.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    e.add_argument("-o", "--out", default="study")
    f = sub.add_parser("fixed", help="discretisation error on one buckling pattern; spread between patterns")
    f.add_argument("stem")
    f.add_argument("--source", default="16")
    f.add_argument("--K", type=int, nargs="+", default=[6, 8, 12, 16, 24])
    f.add_argument("--on", nargs="*", default=["auto"], help="tags whose subdivision (from their file) is used too")
    f.add_argument("--triple", nargs=3, default=["6", "12", "24"])
    f.add_argument("--at", type=float, nargs="*", help="strains (default all)")
    f.add_argument("--spread", help="one element count: the spread over the patterns of --sources on it")
    f.add_argument("--sources", nargs="*", default=["6", "8", "12", "16"])
    f.add_argument("--bow", type=float, default=0.01)
    f.add_argument("--tol-force", type=float)
    f.add_argument("-o", "--out", default="study")
    b = sub.add_parser("branches", help="buckling patterns of curves run with --states")
    b.add_argument("stem")
    b.add_argument("tags", nargs="+")
    b.add_argument("--bow", type=float, default=0.01, help="bowed: midpoint offset over chord above this")
    b.add_argument("--cross", nargs=2, metavar=("A", "B"), help="re-converge A's states on B's subdivision")
    b.add_argument("--at", type=float, nargs="+", default=[0.1063, 0.3], help="strains for --cross")
    b.add_argument("--tol-force", type=float, help="the re-convergence's force tolerance (default the "
                   "curves' 1e-8; --cross A A with a smaller one: is A's state converged?)")
    b.add_argument("-o", "--out", default="study")
    args = p.parse_args(argv)
    {"run": run, "table": table, "limit": limit_table, "compare": compare, "ensemble": ensemble,
     "branches": branches, "fixed": fixed}[args.cmd](args)


if __name__ == "__main__":
    main()
