/*
 * One trial of the analytic two-joint plant in plain C: a benchmark reference.
 *
 * The same computation as bmc.plants.analytic._trial_loop (numba), in the same order of
 * operations: the two-link dynamics of eq. (1) with the inertia of eq. (4) and the plant's
 * friction law, the hybrid controller of eq. (2) (bmc.control.feedback_law, saturate), the
 * sensor model of bmc.plants.measure.measure, classical RK4 with `substeps` steps per control
 * period and the torque held over the period. `bmc bench` times it (c_trial_ms) as the cost of a
 * trial of this arm without an interpreter; tests check it against the numba loop.
 *
 * Arrays are C-ordered (n, 2), time-major. p is the plant's parameter vector (the _A11 ... _IEPS
 * indices of bmc.plants.analytic). Returns the first sample index whose state is not finite, or
 * -1.
 */
#include <math.h>

enum { A11, A22, A, ROTOR2, D1, D2, RHO1, RHO2, EX1, EX2, IVS, IEPS };

static double friction(double v, double d, double rho, double excess, double inv_vs,
                       double inv_eps)
{
    double x = v * inv_eps;
    double s;
    if (x > 19.1)
        s = 1.0;
    else if (x < -19.1)
        s = -1.0;
    else
        s = tanh(x);
    double f = d * v + rho * s;
    if (excess != 0.0) {
        x = v * inv_vs;
        if (x * x < 40.0)
            f = f + excess * exp(-x * x) * s;
    }
    return f;
}

static void accel(double c2, double s2, double v1, double v2, double u1, double u2,
                  const double *p, double *acc1, double *acc2)
{
    double a = p[A];
    double h11 = p[A11] + 2.0 * a * c2;
    double h12 = p[A22] + a * c2;
    double h22 = p[A22] + p[ROTOR2];
    double f1 = friction(v1, p[D1], p[RHO1], p[EX1], p[IVS], p[IEPS]);
    double f2 = friction(v2, p[D2], p[RHO2], p[EX2], p[IVS], p[IEPS]);
    double r1 = u1 + a * s2 * (2.0 * v1 * v2 + v2 * v2) - f1;
    double r2 = u2 - a * s2 * v1 * v1 - f2;
    double inv_det = 1.0 / (h11 * h22 - h12 * h12);
    *acc1 = (h22 * r1 - h12 * r2) * inv_det;
    *acc2 = (h11 * r2 - h12 * r1) * inv_det;
}

static void turn(double c, double s, double d, double *c_out, double *s_out)
{
    double cd, sd;
    if (fabs(d) <= 0.02) {
        double d2 = d * d;
        cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0))));
        sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))));
    } else {
        cd = cos(d);
        sd = sin(d);
    }
    *c_out = c * cd - s * sd;
    *s_out = s * cd + c * sd;
}

static double saturate(double u, double limit)
{
    double low = u > -limit ? u : -limit;
    return low < limit ? low : limit;
}

static void measure(double q, double qd, double noise, double q_step, double v_step,
                    double *q_out, double *qd_out)
{
    if (noise != 0.0)
        qd = qd + noise;
    if (q_step > 0.0) {
        q = floor(q / q_step + 0.5) * q_step;
        qd = floor(qd / v_step + 0.5) * v_step;
    }
    *q_out = q;
    *qd_out = qd;
}

long bmc_two_link_trial(long n, const double *q0, const double *qd0, const double *ff,
                        const double *qr, const double *qdr, const double *kv, const double *kp,
                        const double *ctrl_limit, const double *act_limit, const double *p,
                        long substeps, double dt, double q_step, double v_step,
                        const double *noise, double *q_m, double *qd_m, double *q_t, double *qd_t,
                        double *torque, double *fb)
{
    double h = dt / (double)substeps;
    double hh = 0.5 * h;
    double h6 = h / 6.0;
    double x1 = q0[0], x2 = q0[1], v1 = qd0[0], v2 = qd0[1];
    double u[2];
    for (long k = 0; k < n; k++) {
        q_t[2 * k] = x1;
        q_t[2 * k + 1] = x2;
        qd_t[2 * k] = v1;
        qd_t[2 * k + 1] = v2;
        for (int j = 0; j < 2; j++) {
            long i = 2 * k + j;
            double qm, vm;
            measure(q_t[i], qd_t[i], noise[i], q_step, v_step, &qm, &vm);
            q_m[i] = qm;
            qd_m[i] = vm;
            fb[i] = -kv[j] * (vm - qdr[i]) - kp[j] * (qm - qr[i]);
            u[j] = saturate(saturate(ff[i] + fb[i], ctrl_limit[j]), act_limit[j]);
            torque[i] = u[j];
        }
        if (k == n - 1)
            break;
        double u1 = u[0], u2 = u[1];
        double cx = cos(x2), sx = sin(x2);
        for (long step = 0; step < substeps; step++) {
            double a1, b1, a2, b2, a3, b3, a4, b4, c, s;
            accel(cx, sx, v1, v2, u1, u2, p, &a1, &b1);
            double y1 = v1 + hh * a1, y2 = v2 + hh * b1;
            turn(cx, sx, hh * v2, &c, &s);
            accel(c, s, y1, y2, u1, u2, p, &a2, &b2);
            double z1 = v1 + hh * a2, z2 = v2 + hh * b2;
            turn(cx, sx, hh * y2, &c, &s);
            accel(c, s, z1, z2, u1, u2, p, &a3, &b3);
            double w1 = v1 + h * a3, w2 = v2 + h * b3;
            turn(cx, sx, h * z2, &c, &s);
            accel(c, s, w1, w2, u1, u2, p, &a4, &b4);
            double dx2 = h6 * (v2 + 2.0 * (y2 + z2) + w2);
            x1 += h6 * (v1 + 2.0 * (y1 + z1) + w1);
            x2 += dx2;
            turn(cx, sx, dx2, &cx, &sx);
            v1 += h6 * (a1 + 2.0 * (a2 + a3) + a4);
            v2 += h6 * (b1 + 2.0 * (b2 + b3) + b4);
        }
        if (!(isfinite(x1) && isfinite(x2) && isfinite(v1) && isfinite(v2)))
            return k + 1;
    }
    return -1;
}
