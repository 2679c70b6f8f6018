#!/usr/bin/env python3
"""scipy peer of bench_fit: per bench log, read + fit + covariance with
scipy.optimize.curve_fit on the same models, windows and weights as lib/fit:
  normal:     delta(F) = dc + d0 (1 - exp(-F/Fy)) + (3F/(4E*sqrt(R*)))^(2/3), window F >= 0.04 N
              from where force leaves the noise floor to the peak; sigma_i^2 = sd^2 + (d delta/dF)^2 sF^2
  tangential: Mindlin-Deresiewicz per leg (virgin + Masing), mu, delta_slip, origin shift
Prints 'scipy NAME median_ms X result Y' lines like bench_fit.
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
    meta, header, rows = {}, None, []
    side = path.rsplit(".", 1)[0] + ".meta.toml"
    try:
        for line in open(side, encoding="utf-8"):
            if "=" in line:
                k, v = line.split("=", 1)
                meta[k.strip()] = v.strip().strip('"')
    except OSError:
        pass
    with open(path, encoding="utf-8-sig") as f:
        for raw in f:
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                if header is None and ":" in line:
                    k, v = line[1:].split(":", 1)
                    meta.setdefault(k.strip(), v.strip())
                continue
            if header is None:
                delim = ";" if ";" in line else ("\t" if "\t" in line else ",")
                header = [h.strip() for h in line.split(delim)]
                continue
            if delim == ";":
                line = line.replace(",", ".")
            rows.append([float(x) for x in line.split(delim)[:len(header)]])
    data = np.array(rows)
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
    dt, ft, fn = d[:, 3], d[:, 4], d[:, 2]
    step = np.sign(np.round(np.diff(dt) / 0.02e-6))
    rev = [i + 1 for i in range(1, len(step)) if step[i] != 0 and step[i - 1] != 0 and step[i] != step[i - 1]]
    bounds = [0] + rev[:1] + [len(dt)]
    out = None
    for k in range(len(bounds) - 1):
        a, b = bounds[k], bounds[k + 1]
        x, y = dt[a:b], ft[a:b]
        N = fn[a:b].mean()
        if k == 0:
            peak = np.abs(y).max()
            first = np.abs(y) < 0.15 * peak
            c1, c0 = np.polyfit(x[first][:max(3, first.argmin())], y[first][:max(3, first.argmin())], 1)
            x0, T0, virgin = -c0 / c1, 0.0, True
        else:
            x0, T0, virgin = dt[a - 1], ft[a - 5:a].mean(), False

        def model(x, mu, dsu, shiftu):
            ds = dsu * 1e-6
            if virgin:
                T = T0 + mindlin(x - (x0 + shiftu * 1e-8), mu, N, ds)
            else:
                T = T0 - 2 * mindlin((x0 - x) / 2, mu, N, ds)
            return np.clip(T, -mu * N, mu * N)

        mu0 = np.abs(y[-len(y) // 5:]).mean() / N
        p, cov = curve_fit(model, x, y, p0=[mu0, 3.0, 0.0],
                           bounds=([1e-3, 1e-3, -30], [3, 1000, 30]), method="trf")
        if out is None:
            out = (p[1] * 1e-6, np.sqrt(np.diag(cov))[1] * 1e-6)
    return out


def main():
    shared = sys.argv[1] if len(sys.argv) > 1 else "../shared"
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    total = 0.0
    for name in ["LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv", "LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"]:
        path = f"{shared}/data/bench/{name}"
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            meta, d = read_log(path)
            test = meta.get("test", "normal")
            res = fit_normal(meta, d) if test == "normal" else fit_tangential(meta, d)
            times.append((time.perf_counter() - t0) * 1e3)
        med = float(np.median(times))
        total += med
        print(f"scipy {name} median_ms {med:.3f} result {res[0]:.6g}")
    print(f"scipy TOTAL median_ms {total:.3f}")


if __name__ == "__main__":
    main()
