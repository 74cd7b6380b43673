/*
 * A fixed-rate control loop in C around the quadctl C ABI: the controller flies the helix of
 * the paper's Example 4.3 (x = 0.5 cos(t/2), y = 0.5 sin(t/2), z = 1 + t/10, psi = pi/3) from
 * the example's initial state, on a rigid-body plant written here (Newton for the position,
 * Euler's equations for the attitude, RK4; no disturbances, no model uncertainty).
 *
 *   fixed_rate_loop [controller] [vehicle] [rate_hz] [seconds] [--realtime]
 *   (defaults: rbfnn-intsmc paper 1000 10)
 *
 * Each period k runs at the grid time t = k h, h = 1 / rate_hz (as quadctl's closed loop):
 * read the state, sample the reference, one quadctl_controller_update, apply the output for
 * one period. By default the loop runs as fast as it can (simulated time); with --realtime it
 * sleeps to absolute deadlines t0 + k / rate_hz (CLOCK_MONOTONIC), as a flight computer's
 * timer would pace it.
 *
 * Output: one line per period with t, the state (12), the reference (12), the output (4),
 * w_norm, f_hat (3) and the flags, every double printed with %a (exact, hexadecimal), so that
 * tests/test_ffi.py can replay the inputs through quadctl.Controller and compare bit for bit.
 * A summary goes to stderr. The plant has the paper's vehicle's mass and inertia.
 *
 * Build (from the repository root):
 *   cargo build -p quadctl-ffi --no-default-features --profile firmware
 *   cc -std=c11 -O2 -Irust/quadctl-ffi/include rust/quadctl-ffi/examples/fixed_rate_loop.c \
 *      target/firmware/libquadctl_ffi.a -lm -o fixed_rate_loop
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "quadctl.h"

/* The paper's vehicle (Table 1). */
static const double MASS = 0.74, GRAVITY = 9.81;
static const double INERTIA[3] = {0.004, 0.004, 0.0084};

/* ---- Plant ------------------------------------------------------------------------------- */

/* d/dt of the 12-state under thrust u[0] and Euler-coordinate torque u[1..3] (eq. 26 of the
 * paper, written through the body rates: omega = W(eta) eta_d, tau_body = W^-T tau,
 * I omega_d = tau_body - omega x I omega, eta_dd = W^-1 (omega_d - W_d eta_d)). */
static void derivative(const double s[12], const double u[4], double ds[12]) {
    const double sf = sin(s[3]), cf = cos(s[3]), st = sin(s[4]), ct = cos(s[4]);
    const double sp = sin(s[5]), cp = cos(s[5]), tt = st / ct;
    const double fd = s[9], td = s[10], pd = s[11];
    const double a = u[0] / MASS;

    for (int i = 0; i < 6; i++) ds[i] = s[i + 6];
    ds[6] = a * (cp * st * cf + sp * sf);
    ds[7] = a * (sp * st * cf - cp * sf);
    ds[8] = a * ct * cf - GRAVITY;

    const double w[3] = {fd - st * pd, cf * td + sf * ct * pd, -sf * td + cf * ct * pd};
    const double tb[3] = {
        u[1],
        sf * tt * u[1] + cf * u[2] + sf / ct * u[3],
        cf * tt * u[1] - sf * u[2] + cf / ct * u[3],
    };
    const double iw[3] = {INERTIA[0] * w[0], INERTIA[1] * w[1], INERTIA[2] * w[2]};
    const double wd[3] = {
        (tb[0] - (w[1] * iw[2] - w[2] * iw[1])) / INERTIA[0],
        (tb[1] - (w[2] * iw[0] - w[0] * iw[2])) / INERTIA[1],
        (tb[2] - (w[0] * iw[1] - w[1] * iw[0])) / INERTIA[2],
    };
    /* omega_d - W_d eta_d */
    const double v[3] = {
        wd[0] + ct * td * pd,
        wd[1] + sf * fd * td - (cf * ct * fd - sf * st * td) * pd,
        wd[2] + cf * fd * td + (sf * ct * fd + cf * st * td) * pd,
    };
    ds[9] = v[0] + sf * tt * v[1] + cf * tt * v[2];
    ds[10] = cf * v[1] - sf * v[2];
    ds[11] = (sf * v[1] + cf * v[2]) / ct;
}

/* One classical RK4 step of length h with u held. */
static void rk4(double s[12], const double u[4], double h) {
    double k1[12], k2[12], k3[12], k4[12], tmp[12];
    derivative(s, u, k1);
    for (int i = 0; i < 12; i++) tmp[i] = s[i] + 0.5 * h * k1[i];
    derivative(tmp, u, k2);
    for (int i = 0; i < 12; i++) tmp[i] = s[i] + 0.5 * h * k2[i];
    derivative(tmp, u, k3);
    for (int i = 0; i < 12; i++) tmp[i] = s[i] + h * k3[i];
    derivative(tmp, u, k4);
    for (int i = 0; i < 12; i++) s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* ---- Reference: Example 4.3 --------------------------------------------------------------- */

static void reference(double t, double r[12]) {
    const double w = 0.5, s = sin(w * t), c = cos(w * t);
    const double pos[3] = {0.5 * c, 0.5 * s, 1.0 + 0.1 * t};
    const double vel[3] = {-0.5 * w * s, 0.5 * w * c, 0.1};
    const double acc[3] = {-0.5 * w * w * c, -0.5 * w * w * s, 0.0};
    for (int i = 0; i < 3; i++) {
        r[i] = pos[i];
        r[3 + i] = vel[i];
        r[6 + i] = acc[i];
    }
    r[9] = 3.14159265358979323846 / 3.0;
    r[10] = 0.0;
    r[11] = 0.0;
}

/* ---- Pacing (--realtime) ------------------------------------------------------------------ */

static void sleep_until(const struct timespec *t0, long long offset_ns) {
    struct timespec deadline = *t0;
    long long ns = (long long)deadline.tv_nsec + offset_ns;
    deadline.tv_sec += (time_t)(ns / 1000000000LL);
    deadline.tv_nsec = (long)(ns % 1000000000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, NULL) != 0) {
        /* interrupted by a signal: sleep again until the same absolute deadline */
    }
}

/* ---- The loop ----------------------------------------------------------------------------- */

static quadctl_controller_storage storage; /* the caller owns the controller's memory */

static void print_doubles(const double *v, int n) {
    for (int i = 0; i < n; i++) printf(" %a", v[i]);
}

int main(int argc, char **argv) {
    const char *name = "rbfnn-intsmc", *vehicle = "paper";
    double rate_hz = 1000.0, seconds = 10.0;
    int realtime = 0, positional = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--realtime") == 0) {
            realtime = 1;
        } else if (positional == 0) {
            name = argv[i], positional++;
        } else if (positional == 1) {
            vehicle = argv[i], positional++;
        } else if (positional == 2) {
            rate_hz = atof(argv[i]), positional++;
        } else if (positional == 3) {
            seconds = atof(argv[i]), positional++;
        } else {
            fprintf(stderr, "usage: %s [controller] [vehicle] [rate_hz] [seconds] [--realtime]\n", argv[0]);
            return 2;
        }
    }

    if (quadctl_controller_size() > sizeof storage || quadctl_controller_align() > QUADCTL_CONTROLLER_ALIGN) {
        fprintf(stderr, "quadctl.h does not match the library\n");
        return 1;
    }
    quadctl_controller *c = (quadctl_controller *)&storage;
    int code = quadctl_controller_init_vehicle(c, name, vehicle, rate_hz);
    if (code != QUADCTL_OK) {
        fprintf(stderr, "init(%s, %s, %g): %s (%d)\n", name, vehicle, rate_hz, quadctl_error_message(code), code);
        return 1;
    }
    quadctl_controller_reset(c); /* before arming */

    const double h = 1.0 / rate_hz;
    const long long ticks = (long long)(seconds * rate_hz + 0.5);
    double state[12] = {0.5, 0.0, 1.0, 0.0, 0.0, 0.5, 0, 0, 0, 0, 0, 0};
    double ref[12], u[4];
    quadctl_diagnostics d;
    long long late = 0;
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);

    printf("# quadctl fixed_rate_loop: controller %s, vehicle %s, rate %a Hz, %lld periods\n", name, vehicle,
           rate_hz, ticks);
    printf("# columns: t state[12] reference[12] out[4] w_norm f_hat[3] flags\n");
    for (long long k = 0; k < ticks; k++) {
        const long long deadline_ns = (long long)(k * 1e9 / rate_hz);
        if (realtime) {
            struct timespec now;
            sleep_until(&t0, deadline_ns);
            clock_gettime(CLOCK_MONOTONIC, &now);
            late += (now.tv_sec - t0.tv_sec) * 1000000000LL + (now.tv_nsec - t0.tv_nsec) > deadline_ns + 1000000LL;
        }
        const double t = (double)k * h; /* grid time: a product, never a running sum */
        reference(t, ref);
        code = quadctl_controller_update(c, t, state, ref, u);
        if (code != QUADCTL_OK) {
            fprintf(stderr, "update at t = %g: %s (%d); failsafe\n", t, quadctl_error_message(code), code);
            return 1;
        }
        quadctl_controller_diagnostics(c, &d);
        printf("%a", t);
        print_doubles(state, 12);
        print_doubles(ref, 12);
        print_doubles(u, 4);
        printf(" %a", d.w_norm);
        print_doubles(d.f_hat, 3);
        printf(" %u\n", (unsigned)d.flags);
        rk4(state, u, h); /* the vehicle flies one period on this command */
    }

    const double t_end = (double)ticks * h;
    reference(t_end, ref);
    const double e = sqrt(pow(ref[0] - state[0], 2) + pow(ref[1] - state[1], 2) + pow(ref[2] - state[2], 2));
    fprintf(stderr, "%s on %s at %g Hz: %lld periods, position error at t = %g s: %.3g m", name, vehicle, rate_hz,
            ticks, t_end, e);
    if (realtime) fprintf(stderr, ", %lld periods started more than 1 ms late", late);
    fprintf(stderr, "\n");
    return isfinite(e) ? 0 : 1;
}
