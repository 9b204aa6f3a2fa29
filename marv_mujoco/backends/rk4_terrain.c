#include <math.h>
#define MAXN 16
#define MAXS (MAXN + 12)
/* kinematic_terrain.rk4 of marv_mujoco/backends/kinematic_terrain.py in C, operation for
   operation (with terrain.Surface.gradient_at): compiled without FMA contraction it gives
   the same doubles (rk4_kernel.py checks this before it is used). z: the grid's heights,
   row-major (nrow, ncol); geo: x0, y0, dx, dy; nrow = 0: no grid (zero gradient). A
   non-finite position returns a NaN state: Python then says how it blew up. */
static int gradient(double x, double y, const double *z, int nrow, int ncol, const double *geo,
                    double *gx, double *gy) {
    if (nrow == 0) { *gx = 0.0; *gy = 0.0; return 1; }
    if (!isfinite(x) || !isfinite(y)) return 0;
    double fx = (x - geo[0]) / geo[2], fy = (y - geo[1]) / geo[3];
    double mx = (double)ncol - 1.0, my = (double)nrow - 1.0;
    fx = (0.0 > fx) ? 0.0 : fx; fx = (mx < fx) ? mx : fx;   /* min(max(v, 0.0), m) */
    fy = (0.0 > fy) ? 0.0 : fy; fy = (my < fy) ? my : fy;
    int j = (int)fx, i = (int)fy;
    if (j > ncol - 2) j = ncol - 2;
    if (i > nrow - 2) i = nrow - 2;
    const double *r0 = z + (long)i * ncol, *r1 = r0 + ncol;
    if (fx - j >= fy - i) {
        double b = r0[j + 1];
        *gx = (b - r0[j]) / geo[2]; *gy = (r1[j + 1] - b) / geo[3];
    } else {
        double c = r1[j];
        *gx = (r1[j + 1] - c) / geo[2]; *gy = (c - r0[j]) / geo[3];
    }
    return 1;
}

static int rates(const double *x, int n, const double *lp, const double *li, const double *k,
                 const double *z, int nrow, int ncol, const double *geo, double *out) {
    double t1 = k[0], t2 = k[1], t3 = k[2], t4 = k[3], nt5 = k[4], t6 = k[5], c0 = k[6], c1 = k[7];
    double bx = k[8], by = k[9], bz = k[10], br = k[11], kv0 = k[12], kv1 = k[13], kv2 = k[14], kv3 = k[15];
    double gx, gy;
    if (!gradient(x[0], x[1], z, nrow, ncol, geo, &gx, &gy)) return 0;
    double u = x[n + 3], w = x[n + 4];
    double c = cos(x[2]), s = sin(x[2]);
    double rise = gx * c + gy * s, q = 1.0 + rise * rise;
    double v = u / sqrt(q), turn = w * q / sqrt(1.0 + gx * gx + gy * gy);
    out[0] = v * c; out[1] = v * s; out[2] = turn;
    double up = v, wp = turn, prev = x[2];
    for (int i = 1; i <= n; i++) {
        double cur = x[2 + i], g = prev - cur, cg = cos(g), sg = sin(g), lw = lp[i - 1] * wp;
        double nu = up * cg + lw * sg, nw = (up * sg - lw * cg) / li[i - 1];
        up = nu; wp = nw; out[2 + i] = wp; prev = cur;
    }
    out[n + 3] = (t3 * w * w - t4 * u + c0) / t1;
    out[n + 4] = (nt5 * u * w - t6 * w + c1) / t2;
    double yaw = x[n + 8], vx = x[n + 9], vy = x[n + 10], vz = x[n + 11], vr = x[n + 12];
    double cy = cos(yaw), sy = sin(yaw);
    out[n + 5] = vx; out[n + 6] = vy; out[n + 7] = vz; out[n + 8] = vr;
    out[n + 9] = cy * bx - sy * by - kv0 * vx;
    out[n + 10] = sy * bx + cy * by - kv1 * vy;
    out[n + 11] = bz - kv2 * vz;
    out[n + 12] = br - kv3 * vr;
    return 1;
}

void rk4_terrain(double *x, int n, const double *lp, const double *li, const double *k,
                 int steps, double h, const double *z, int nrow, int ncol, const double *geo) {
    int m = n + 13;
    double half = 0.5 * h, sixth = h / 6.0;
    double k1[MAXS], k2[MAXS], k3[MAXS], k4[MAXS], st[MAXS];
    for (int step = 0; step < steps; step++) {
        int ok = rates(x, n, lp, li, k, z, nrow, ncol, geo, k1);
        for (int i = 0; ok && i < m; i++) st[i] = x[i] + half * k1[i];
        ok = ok && rates(st, n, lp, li, k, z, nrow, ncol, geo, k2);
        for (int i = 0; ok && i < m; i++) st[i] = x[i] + half * k2[i];
        ok = ok && rates(st, n, lp, li, k, z, nrow, ncol, geo, k3);
        for (int i = 0; ok && i < m; i++) st[i] = x[i] + h * k3[i];
        ok = ok && rates(st, n, lp, li, k, z, nrow, ncol, geo, k4);
        if (!ok) { for (int i = 0; i < m; i++) x[i] = NAN; return; }
        for (int i = 0; i < m; i++) x[i] = x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}
