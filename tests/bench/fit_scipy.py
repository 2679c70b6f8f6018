#!/usr/bin/env python3
"""scipy peer of bench_fit: per bench log, read + fit + covariance with
scipy.optimize.curve_fit on the same models, windows and weights as lib/fit:
  normal:     delta(F) = dc + d0 (1 - exp(-F/Fy)) + (3F/(4E*sqrt(R*)))^(2/3), window F >= 0.04 N
              from where force leaves the noise floor to the peak; sigma_i^2 = sd^2 + (d delta/dF)^2 sF^2
  tangential: Mindlin-Deresiewicz per leg (virgin + Masing), mu, delta_slip, origin shift
Prints 'scipy NAME median_ms X cpu_ms C result Y' lines like bench_fit (wall and
process-CPU medians). The reader parses the numeric block with numpy's C parser.
usage: fit_scipy.py SHARED_DIR [REPEATS]"""
import re
import sys
import time

import numpy as np
from scipy.optimize import curve_fit

UNITS = {"s": 1.0, "ms": 1e-3, "min": 60.0, "n": 1.0, "mn": 1e-3, "kn": 1e3,
         "m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9}
CANON = {"time_s": 1.0, "normal_disp_um": 1e-6, "normal_force_n": 1.0,
         "tangential_disp_um": 1e-6, "tangential_force_n": 1.0}


def read_log(path):
    # Header and units in Python, the numeric block with numpy's C parser (np.loadtxt), as
    # a user would read such a file.
    meta, header, body = {}, None, []
    side = path.rsplit(".", 1)[0] + ".meta.toml"
    try:
        for line in open(side, encoding="utf-8"):
            if "=" in line:
                k, v = line.split("=", 1)
                meta[k.strip()] = v.strip().strip('"')
    except OSError:
        pass
    with open(path, encoding="utf-8-sig") as f:
        lines = f.read().splitlines()
    for n, raw in enumerate(lines):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if ":" in line:
                k, v = line[1:].split(":", 1)
                meta.setdefault(k.strip(), v.strip())
            continue
        delim = ";" if ";" in line else ("\t" if "\t" in line else ",")
        header = [h.strip() for h in line.split(delim)]
        body = lines[n + 1:]
        break
    if delim == ";":
        body = [b.replace(",", ".") for b in body]
    data = np.loadtxt(body, delimiter=delim, comments="#", usecols=range(len(header)), ndmin=2)
    scale = []
    for h in header:
        m = re.search(r"[\[(]([^\])]+)[\])]", h)
        scale.append(UNITS[m.group(1).lower()] if m else CANON.get(h.lower(), 1.0))
    data = data * np.array(scale)
    return meta, data  # columns: time, dn, Fn, dt, Ft (bench order)


def fit_normal(meta, d):
    t, dn, fn = d[:, 0], d[:, 1], d[:, 2]
    r1, r2 = float(meta["radius1_mm"]) * 1e-3, float(meta["radius2_mm"]) * 1e-3
    nu = float(meta["poisson"])
    rs = r1 * r2 / (r1 + r2)
    peak = int(np.argmax(fn))
    q = 0.02 / np.sqrt(12)
    above = fn > 3 * q
    run = np.convolve(above.astype(int), np.ones(5, int), "valid") == 5
    contact = int(np.argmax(run))
    app = slice(0, max(contact - 10, 10))
    fb = fn[app].mean()
    sF = max(fn[app].std(), q)
    lin = np.polyfit(t[app], dn[app], 1)
    sd = max((dn[app] - np.polyval(lin, t[app])).std(), 0.01e-6 / np.sqrt(12))
    w = np.arange(contact, peak + 1)
    F = fn[w] - fb
    keep = F >= max(0.04, 3 * sF)
    F, D = F[keep], dn[w][keep]

    def model(F, E, d0, dc, Fy):
        es = E / (2 * (1 - nu * nu))
        return dc + d0 * 1e-6 * (1 - np.exp(-F / Fy)) + (3 * F / (4 * es * np.sqrt(rs))) ** (2 / 3)

    top = F >= 0.5 * F.max()
    c1, c0 = np.polyfit(D[top], F[top] ** (2 / 3), 1)
    E0 = 2 * (1 - nu * nu) * 3 * c1 ** 1.5 / (4 * np.sqrt(rs))
    dc0 = dn[contact]
    p0 = [E0 / 1e9, max((-c0 / c1 - dc0) * 1e6, 1e-3), dc0 * 1e6, 0.05 * F.max()]

    def scaled(F, Eg, d0u, dcu, Fy):
        return model(F, Eg * 1e9, d0u, dcu * 1e-6, Fy) * 1e6

    def sigma(p):
        es = p[0] * 1e9 / (2 * (1 - nu * nu))
        c = p[1] * 1e-6 / p[3] * np.exp(-F / p[3]) + 2 / 3 * (3 * F / (4 * es * np.sqrt(rs))) ** (2 / 3) / F
        return np.sqrt(sd ** 2 + (c * sF) ** 2) * 1e6

    lo = [0.1, 0.0, dc0 * 1e6 - 2, 1e-4]
    hi = [2000, 50, D[0] * 1e6 + 0.05, F.max()]
    p = p0
    for _ in range(2):
        p, cov = curve_fit(scaled, F, D * 1e6, p0=p, sigma=sigma(p), bounds=(lo, hi), method="trf")
    return p[0] * 1e9, np.sqrt(np.diag(cov))[0] * 1e9


def mindlin(u, mu, N, ds):
    s = np.sign(u)
    x = np.minimum(np.abs(u) / ds, 1.0)
    return s * mu * N * (1 - (1 - x) ** 1.5)


def fit_tangential(meta, d):
    # As lib/fit/tangential_fit.cpp: legs split at reversals; each leg fitted alone, then all
    # legs together (shared mu, delta_slip) when there are several; three passes per fit
    # (weights from the noise estimate, then the rise and the plateau weighted by their own
    # residual RMS), each warm-started from the last; origin shift fitted only with a virgin leg.
    t, dt, ft, fn = d[:, 0], d[:, 3], d[:, 4], d[:, 2]
    q = 1 / np.sqrt(12)
    step = np.sign(np.round(np.diff(dt) / 0.02e-6))
    rev = [i + 1 for i in range(1, len(step)) if step[i] != 0 and step[i - 1] != 0 and step[i] != step[i - 1]]
    bounds = [0] + rev[:1] + [len(dt)]
    legs, pooled, pooled_n, disp_var = [], 0.0, 0, []
    for k in range(len(bounds) - 1):
        a, b = bounds[k], bounds[k + 1]
        x, y = dt[a:b], ft[a:b]
        N = fn[a:b].mean()
        pooled += fn[a:b].var(ddof=1) * (b - a - 1)
        pooled_n += b - a - 1
        lin = np.polyfit(t[a:b], x, 1)
        disp_var.append(((x - np.polyval(lin, t[a:b])) ** 2).sum() / (b - a - 2))
        if k == 0:
            peak = np.abs(y).max()
            first = np.abs(y) < 0.15 * peak
            c1, c0 = np.polyfit(x[first][:max(3, first.argmin())], y[first][:max(3, first.argmin())], 1)
            x0, T0, virgin = -c0 / c1, 0.0, True
        else:
            x0, T0, virgin = dt[a - 1], ft[a - 5:a].mean(), False
        legs.append((x, y, N, x0, T0, virgin))
    sT = max(np.sqrt(pooled / pooled_n), 0.02 * q)
    sD = max(np.sqrt(np.mean(disp_var)), 0.01e-6 * q)

    def fit(group):
        X = np.concatenate([g[0] for g in group])
        Y = np.concatenate([g[1] for g in group])
        G = np.concatenate([np.full(len(g[0]), i) for i, g in enumerate(group)])
        virgin_any = any(g[5] for g in group)

        def law(x_all, p):
            mu, ds = p[0], p[1] * 1e-6
            shift = p[2] * 1e-8 if len(p) > 2 else 0.0
            T = np.empty(len(x_all))
            for i, (_, _, N, x0, T0, virgin) in enumerate(group):
                m = G == i
                x = x_all[m]
                if virgin:
                    v = T0 + mindlin(x - (x0 + shift), mu, N, ds)
                else:
                    v = T0 - 2 * mindlin((x0 - x) / 2, mu, N, ds)
                T[m] = np.clip(v, -mu * N, mu * N)
            return T

        def model(idx, *p):
            return law(X, p)

        idx = np.arange(len(X))
        mu0 = np.mean([np.abs(g[1][-len(g[1]) // 5:]).mean() / g[2] for g in group])
        p = [mu0, 3.0, 0.0] if virgin_any else [mu0, 3.0]
        lo, hi = ([1e-3, 1e-3, -30], [3, 1000, 30]) if virgin_any else ([1e-3, 1e-3], [3, 1000])
        for rnd in range(3):
            if rnd == 0:
                h = max(1e-3 * p[1] * 1e-6, 1e-12)
                slope = (law(X + h, p) - law(X - h, p)) / (2 * h)
                sigma = np.sqrt(sT ** 2 + (slope * sD) ** 2)
            else:
                r = Y - model(idx, *p)
                reach = np.array([p[1] * 1e-6 * (1 if g[5] else 2) for g in group])[G]
                origin = np.array([g[3] for g in group])[G]
                plateau = np.abs(X - origin) > reach
                sigma = np.empty(len(X))
                for region in (False, True):
                    m = plateau == region
                    sigma[m] = max(np.sqrt(np.mean(r[m] ** 2)), 0.1 * 0.02 * q) if m.sum() > 5 else sT
            p, cov = curve_fit(model, idx, Y, p0=p, sigma=sigma, bounds=(lo, hi), method="trf")
        return p[1] * 1e-6, np.sqrt(np.diag(cov))[1] * 1e-6

    per_leg = [fit([leg]) for leg in legs]
    return fit(legs) if len(legs) > 1 else per_leg[0]


def main():
    log_dir = sys.argv[1] if len(sys.argv) > 1 else "tests/data/bench"
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    total = total_cpu = 0.0
    for name in ["LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv", "LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"]:
        path = f"{log_dir}/{name}"
        times, cpu = [], []
        for _ in range(repeats):
            c0 = time.process_time()
            t0 = time.perf_counter()
            meta, d = read_log(path)
            test = meta.get("test", "normal")
            res = fit_normal(meta, d) if test == "normal" else fit_tangential(meta, d)
            times.append((time.perf_counter() - t0) * 1e3)
            cpu.append((time.process_time() - c0) * 1e3)
        med, cmed = float(np.median(times)), float(np.median(cpu))
        total += med
        total_cpu += cmed
        print(f"scipy {name} median_ms {med:.3f} cpu_ms {cmed:.3f} result {res[0]:.6g}")
    print(f"scipy TOTAL median_ms {total:.3f} cpu_ms {total_cpu:.3f}")


if __name__ == "__main__":
    main()
