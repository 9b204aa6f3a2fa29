#include <math.h>
#define MAXN 16
/* kinematic._rk4 of marv_mujoco/backends/kinematic.py in C, operation for operation:
   compiled without FMA contraction (-ffp-contract=off) and calling the libm that
   Python's math module calls, it gives the same doubles (rk4_kernel.py checks this
   before it is used). State layout and coefficients as in kinematic._rk4. */
static void stage(double u, double w, const double *psi, const double *d, double a, int n,
                  const double *lp, const double *li, double *out, double *X, double *Y) {
    double p0 = psi[0] + a * d[0], prev = p0, up = u, wp = w;
    out[0] = w;
    for (int i = 1; i <= n; i++) {
        double cur = psi[i] + a * d[i];
        double g = prev - cur, c = cos(g), s = sin(g), lw = lp[i - 1] * wp;
        double nu = up * c + lw * s, nw = (up * s - lw * c) / li[i - 1];
        up = nu; wp = nw; out[i] = wp; prev = cur;
    }
    *X = u * cos(p0); *Y = u * sin(p0);
}
void rk4(double *x, int n, const double *lp, const double *li, const double *k, int steps, double h) {
    double t1 = k[0], t2 = k[1], t3 = k[2], t4 = k[3], nt5 = k[4], t6 = k[5], c0 = k[6], c1 = k[7];
    double bx = k[8], by = k[9], bz = k[10], br = k[11], kv0 = k[12], kv1 = k[13], kv2 = k[14], kv3 = k[15];
    double half = 0.5 * h, sixth = h / 6.0;
    double X = x[0], Y = x[1], psi[MAXN], P1[MAXN], P2[MAXN], P3[MAXN], P4[MAXN];
    for (int i = 0; i <= n; i++) psi[i] = x[2 + i];
    double u = x[n + 3], w = x[n + 4];
    double px = x[n + 5], py = x[n + 6], pz = x[n + 7], yaw = x[n + 8];
    double vx = x[n + 9], vy = x[n + 10], vz = x[n + 11], vr = x[n + 12];
    for (int st = 0; st < steps; st++) {
        double p0 = psi[0], X1 = u * cos(p0), Y1 = u * sin(p0);
        { double up = u, wp = w, prev = psi[0]; P1[0] = w;
          for (int i = 1; i <= n; i++) { double cur = psi[i], g = prev - cur, c = cos(g), s = sin(g), lw = lp[i - 1] * wp;
            double nu = up * c + lw * s, nw = (up * s - lw * c) / li[i - 1]; up = nu; wp = nw; P1[i] = wp; prev = cur; } }
        double U1 = (t3 * w * w - t4 * u + c0) / t1, W1 = (nt5 * u * w - t6 * w + c1) / t2;
        double c = cos(yaw), s = sin(yaw);
        double A1 = c * bx - s * by - kv0 * vx, B1 = s * bx + c * by - kv1 * vy, C1 = bz - kv2 * vz, D1 = br - kv3 * vr;

        double u2 = u + half * U1, w2 = w + half * W1, yw = yaw + half * vr;
        double vx2 = vx + half * A1, vy2 = vy + half * B1, vz2 = vz + half * C1, vr2 = vr + half * D1, X2, Y2;
        stage(u2, w2, psi, P1, half, n, lp, li, P2, &X2, &Y2);
        double U2 = (t3 * w2 * w2 - t4 * u2 + c0) / t1, W2 = (nt5 * u2 * w2 - t6 * w2 + c1) / t2;
        c = cos(yw); s = sin(yw);
        double A2 = c * bx - s * by - kv0 * vx2, B2 = s * bx + c * by - kv1 * vy2, C2 = bz - kv2 * vz2, D2 = br - kv3 * vr2;

        double u3 = u + half * U2, w3 = w + half * W2; yw = yaw + half * vr2;
        double vx3 = vx + half * A2, vy3 = vy + half * B2, vz3 = vz + half * C2, vr3 = vr + half * D2, X3, Y3;
        stage(u3, w3, psi, P2, half, n, lp, li, P3, &X3, &Y3);
        double U3 = (t3 * w3 * w3 - t4 * u3 + c0) / t1, W3 = (nt5 * u3 * w3 - t6 * w3 + c1) / t2;
        c = cos(yw); s = sin(yw);
        double A3 = c * bx - s * by - kv0 * vx3, B3 = s * bx + c * by - kv1 * vy3, C3 = bz - kv2 * vz3, D3 = br - kv3 * vr3;

        double u4 = u + h * U3, w4 = w + h * W3; yw = yaw + h * vr3;
        double vx4 = vx + h * A3, vy4 = vy + h * B3, vz4 = vz + h * C3, vr4 = vr + h * D3, X4, Y4;
        stage(u4, w4, psi, P3, h, n, lp, li, P4, &X4, &Y4);
        double U4 = (t3 * w4 * w4 - t4 * u4 + c0) / t1, W4 = (nt5 * u4 * w4 - t6 * w4 + c1) / t2;
        c = cos(yw); s = sin(yw);
        double A4 = c * bx - s * by - kv0 * vx4, B4 = s * bx + c * by - kv1 * vy4, C4 = bz - kv2 * vz4, D4 = br - kv3 * vr4;

        X += sixth * (X1 + 2.0 * X2 + 2.0 * X3 + X4);
        Y += sixth * (Y1 + 2.0 * Y2 + 2.0 * Y3 + Y4);
        for (int i = 0; i <= n; i++) psi[i] = psi[i] + sixth * (P1[i] + 2.0 * P2[i] + 2.0 * P3[i] + P4[i]);
        u += sixth * (U1 + 2.0 * U2 + 2.0 * U3 + U4);
        w += sixth * (W1 + 2.0 * W2 + 2.0 * W3 + W4);
        px += sixth * (vx + 2.0 * vx2 + 2.0 * vx3 + vx4);
        py += sixth * (vy + 2.0 * vy2 + 2.0 * vy3 + vy4);
        pz += sixth * (vz + 2.0 * vz2 + 2.0 * vz3 + vz4);
        yaw += sixth * (vr + 2.0 * vr2 + 2.0 * vr3 + vr4);
        vx += sixth * (A1 + 2.0 * A2 + 2.0 * A3 + A4);
        vy += sixth * (B1 + 2.0 * B2 + 2.0 * B3 + B4);
        vz += sixth * (C1 + 2.0 * C2 + 2.0 * C3 + C4);
        vr += sixth * (D1 + 2.0 * D2 + 2.0 * D3 + D4);
    }
    x[0] = X; x[1] = Y;
    for (int i = 0; i <= n; i++) x[2 + i] = psi[i];
    x[n + 3] = u; x[n + 4] = w; x[n + 5] = px; x[n + 6] = py; x[n + 7] = pz; x[n + 8] = yaw;
    x[n + 9] = vx; x[n + 10] = vy; x[n + 11] = vz; x[n + 12] = vr;
}
