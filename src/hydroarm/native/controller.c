/* The working design's controller period in C: predictor observer, payload estimate,
 * MRC law one period ahead (or the PID), lag-inverting drive.
 *
 * A translation of the Python reference, operation by operation and in its order:
 * hydroarm.observer.PredictorObserver (correct, predict, predict_ahead, frozen_step and
 * the RK4 substeps of ModelIntegrator.steps), hydroarm.drive.DriveModel
 * (advance_steps, inverse), hydroarm.adaptation (payload_regressor,
 * PayloadEstimator.update), hydroarm.controllers (ObserverController._step_in,
 * _model_terms, _step_out, MRCController.__call__, _law, _law_ahead and
 * PIDController.__call__). hydroarm.native_controller binds it and states what it
 * covers; the tests hold it to the Python reference over whole episodes.
 *
 * The controller's MuJoCo model and its two data (stepping and terms) are the Python
 * controller's own (hydroarm.observer.ModelIntegrator), passed by address; the payload
 * regressor's kinematics run on the arm's own model with a data of its own. Small
 * linear systems are solved by Gaussian elimination with partial pivoting (numpy
 * calls LAPACK: the results agree to rounding, not bit for bit).
 *
 * Units: SI, joint side: q [rad], q' [rad/s], torques and commands [N m].
 */

#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define HX_NMAX 16
#define HX_QMAX 8

#define HX_EXPORT __attribute__((visibility("default")))

/* return codes of hydroarm_ctl_step */
#define HX_OK 0
#define HX_DIVERGED 1   /* the model's state became non-finite or MuJoCo reset it */
#define HX_SINGULAR 2   /* a linear system had no unique solution */
#define HX_BADINPUT 3   /* a non-finite input (the Python checks name it) */

/* The layout is mirrored by hydroarm.native_controller.Context (ctypes): change both. */
typedef struct {
  /* settings */
  int n;            /* joints (the controller model's nv) */
  int delay;        /* the sensor latency compensated [samples], < HX_QMAX */
  int substeps;     /* RK4 steps per period ("rk4" prediction) */
  int frozen;       /* 1: the "frozen" prediction */
  int pid;          /* 0: MRC law, 1: PID law */
  int invert_lag;   /* the drive inverts its lag */
  int predict_law;  /* MRC: the law one period ahead */
  int adapt;        /* payload estimate on */
  int anti_windup;  /* PID: conditional integration */
  int estimates_d;  /* the observer estimates a disturbance (any l_a != 0) */
  int payload_body; /* the payload body of the controller model */
  int tool_site;    /* the tool site of the arm's own model */
  int site_body;    /* that site's body */
  int npending;     /* commands pending (sent since the base) */
  int has_next;     /* next_base holds the base advanced by the first pending command */
  int samples;      /* samples taken */
  double T;            /* control period [s] */
  double lag;          /* drive lag tau [s] */
  double gain;         /* drive gain k */
  double alpha;        /* exp(-T/tau), 0 without lag */
  double s_q, s_v;     /* command sensitivity [s^2], [s] */
  double adapt_gain;   /* min(1, T/tau_m) */
  double max_mass;     /* payload bound [kg] */
  double gravity;      /* g [m/s^2] */
  double radius;       /* payload sphere radius [m] */
  double mass;         /* payload estimate [kg] */
  double kp[HX_NMAX], kd[HX_NMAX], ki[HX_NMAX];
  double lq[HX_NMAX], lv[HX_NMAX], la[HX_NMAX];
  double limit[HX_NMAX];        /* min(torque limit, drive limit) */
  double torque_limit[HX_NMAX]; /* the law-ahead's clip of c0 */
  double base[3 * HX_NMAX];     /* q, q', tau_a at the instant the next reading refers to */
  double next_base[3 * HX_NMAX];
  double now[3 * HX_NMAX];      /* q, q', tau_a now */
  double pending[HX_QMAX * HX_NMAX];
  double dhat[HX_NMAX];         /* disturbance estimate [N m] */
  double err[HX_NMAX];          /* last innovation [rad] */
  double integral[HX_NMAX];     /* PID integral [rad s] */
  double saturated[HX_NMAX];    /* 1.0 where the last command was clipped */
  double estimate[2 * HX_NMAX]; /* q, q' the law used (after the correction) */
  mjModel* m;      /* the controller's model */
  mjData* dstep;   /* its data for the RK4 steps */
  mjData* dterms;  /* its data for M and b */
  mjModel* km;     /* the arm's own model (kinematics) */
  mjData* kdata;   /* a data of the arm's own model */
} hx_ctl;

/* ---- small linear algebra ---------------------------------------------------------- */

/* Solve A X = B in place (A n x n row-major, destroyed; B n x r row-major -> X).
 * Gaussian elimination with partial pivoting. Returns 0, or HX_SINGULAR. */
static int solve(int n, double* A, double* B, int r) {
  for (int k = 0; k < n; k++) {
    int p = k;
    double big = fabs(A[k * n + k]);
    for (int i = k + 1; i < n; i++) {
      double v = fabs(A[i * n + k]);
      if (v > big) {
        big = v;
        p = i;
      }
    }
    if (!(big > 0.0)) return HX_SINGULAR;
    if (p != k) {
      for (int j = 0; j < n; j++) {
        double t = A[k * n + j];
        A[k * n + j] = A[p * n + j];
        A[p * n + j] = t;
      }
      for (int j = 0; j < r; j++) {
        double t = B[k * r + j];
        B[k * r + j] = B[p * r + j];
        B[p * r + j] = t;
      }
    }
    for (int i = k + 1; i < n; i++) {
      double f = A[i * n + k] / A[k * n + k];
      if (f == 0.0) continue;
      for (int j = k + 1; j < n; j++) A[i * n + j] -= f * A[k * n + j];
      for (int j = 0; j < r; j++) B[i * r + j] -= f * B[k * r + j];
    }
  }
  for (int k = n - 1; k >= 0; k--) {
    for (int j = 0; j < r; j++) {
      double s = B[k * r + j];
      for (int i = k + 1; i < n; i++) s -= A[k * n + i] * B[i * r + j];
      B[k * r + j] = s / A[k * n + k];
    }
  }
  return 0;
}

static int finite_all(const double* x, int n) {
  for (int i = 0; i < n; i++)
    if (!isfinite(x[i])) return 0;
  return 1;
}

static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* ---- the model: M, b, one period ------------------------------------------------------ */

/* M(q) (n x n) [kg m^2] and b(q, q') (n) [N m] of the controller model, as
 * ModelIntegrator.mass_matrix_and_bias: mj_fwdPosition, mj_fwdVelocity, mj_fullM,
 * b = qfrc_bias - qfrc_passive. */
static void terms(hx_ctl* c, const double* q, const double* qd, double* M, double* b) {
  const mjModel* m = c->m;
  mjData* d = c->dterms;
  int n = c->n;
  memcpy(d->qpos, q, n * sizeof(double));
  memcpy(d->qvel, qd, n * sizeof(double));
  mj_fwdPosition(m, d);
  mj_fwdVelocity(m, d);
  mj_fullM(m, d, M);
  for (int i = 0; i < n; i++) b[i] = d->qfrc_bias[i] - d->qfrc_passive[i];
}

static int instability_warnings(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
         d->warning[mjWARN_BADQACC].number;
}

/* One period from state (q, q', tau_a) under the held command: out (3n). With the
 * "frozen" prediction, M0 and b0 (if not NULL) are M and b at the state, already
 * evaluated (the same numbers terms() would give: the same calls on the same model). */
static int advance(hx_ctl* c, const double* state, const double* command, double* out,
                   const double* M0, const double* b0) {
  int n = c->n;
  const double* q = state;
  const double* qd = state + n;
  const double* tau = state + 2 * n;
  double target[HX_NMAX];
  for (int i = 0; i < n; i++) target[i] = c->gain * command[i];
  if (c->frozen) {
    /* PredictorObserver.frozen_step */
    double M[HX_NMAX * HX_NMAX], b[HX_NMAX], rhs[2 * HX_NMAX], gap[HX_NMAX];
    if (M0 != NULL) {
      memcpy(M, M0, n * n * sizeof(double));
      memcpy(b, b0, n * sizeof(double));
    } else {
      terms(c, q, qd, M, b);
    }
    for (int i = 0; i < n; i++) {
      gap[i] = tau[i] - target[i];
      rhs[2 * i] = target[i] + c->dhat[i] - b[i];
      rhs[2 * i + 1] = gap[i];
    }
    if (solve(n, M, rhs, 2)) return HX_SINGULAR;
    double T = c->T, half = 0.5 * T * T;
    for (int i = 0; i < n; i++) {
      double a = rhs[2 * i], g = rhs[2 * i + 1];
      out[n + i] = qd[i] + T * a + (T - c->s_v) * g;
      out[i] = q[i] + T * qd[i] + half * a + (half - c->s_q) * g;
      out[2 * n + i] = target[i] + c->alpha * gap[i];
    }
    return finite_all(out, 2 * n) ? HX_OK : HX_DIVERGED;
  }
  /* DriveModel.advance_steps, then ModelIntegrator.steps */
  int steps = c->substeps;
  double dt = c->T / steps;
  double now[HX_NMAX];
  memcpy(now, tau, n * sizeof(double));
  const mjModel* m = c->m;
  mjData* d = c->dstep;
  memcpy(d->qpos, q, n * sizeof(double));
  memcpy(d->qvel, qd, n * sizeof(double));
  int bad = instability_warnings(d);
  double decay = c->lag > 0.0 ? exp(-dt / c->lag) : 0.0;
  double ratio = c->lag > 0.0 ? c->lag / dt : 0.0, rise = 1.0 - decay;
  for (int k = 0; k < steps; k++) {
    for (int i = 0; i < n; i++) {
      double mean;
      if (c->lag == 0.0) {
        mean = target[i];
      } else {
        double gap = now[i] - target[i];
        mean = target[i] + gap * ratio * rise;
        now[i] = target[i] + gap * decay;
      }
      d->qfrc_applied[i] = mean + c->dhat[i];
    }
    mj_step(m, d);
  }
  if (c->lag == 0.0) memcpy(now, target, n * sizeof(double));
  memcpy(out, d->qpos, n * sizeof(double));
  memcpy(out + n, d->qvel, n * sizeof(double));
  memcpy(out + 2 * n, now, n * sizeof(double));
  if (instability_warnings(d) != bad || !finite_all(out, 2 * n)) return HX_DIVERGED;
  return HX_OK;
}

/* ---- the payload estimate -------------------------------------------------------------- */

/* payload_regressor: phi = J^T (g z + J q'' + J' q') [N m/kg], on the arm's own model. */
static void regressor(hx_ctl* c, const double* q, const double* qd, const double* qdd,
                      double* phi) {
  const mjModel* m = c->km;
  mjData* d = c->kdata;
  int n = c->n, nv = m->nv;
  double jacp[3 * HX_NMAX], jdp[3 * HX_NMAX], accel[3];
  memcpy(d->qpos, q, n * sizeof(double));
  memset(d->qvel, 0, nv * sizeof(double));
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_jacSite(m, d, jacp, NULL, c->tool_site);
  memcpy(d->qvel, qd, n * sizeof(double));
  mj_comVel(m, d);
  mj_jacDot(m, d, jdp, NULL, d->site_xpos + 3 * c->tool_site, c->site_body);
  for (int r = 0; r < 3; r++) {
    double s = 0.0, t = 0.0;
    for (int j = 0; j < n; j++) s += jacp[r * nv + j] * qdd[j];
    for (int j = 0; j < n; j++) t += jdp[r * nv + j] * qd[j];
    accel[r] = s + t;
  }
  accel[2] += c->gravity;
  for (int j = 0; j < n; j++) {
    double s = 0.0;
    for (int r = 0; r < 3; r++) s += jacp[r * nv + j] * accel[r];
    phi[j] = s;
  }
}

/* The controller model carries a payload of c->mass (ModelIntegrator.set_model). */
static void use_payload(hx_ctl* c) {
  mjModel* m = c->m;
  int b = c->payload_body;
  double mass = c->mass > 0.0 ? c->mass : 0.0;
  double inertia = c->mass > 0.0 ? 0.4 * c->mass * (c->radius * c->radius) : 0.0;
  m->body_mass[b] = mass;
  for (int k = 0; k < 3; k++) m->body_inertia[3 * b + k] = inertia;
}

/* ObserverController._model_terms at the estimate now: M, b after this sample's
 * payload update. */
static int model_terms(hx_ctl* c, double* M, double* b) {
  int n = c->n;
  const double* q = c->estimate;
  const double* qd = c->estimate + n;
  terms(c, q, qd, M, b);
  if (!c->adapt) return HX_OK;
  double A[HX_NMAX * HX_NMAX], qdd[HX_NMAX], phi[HX_NMAX];
  memcpy(A, M, n * n * sizeof(double));
  for (int i = 0; i < n; i++) qdd[i] = c->now[2 * n + i] + c->dhat[i] - b[i];
  if (solve(n, A, qdd, 1)) return HX_SINGULAR;
  regressor(c, q, qd, qdd, phi);
  double pd = 0.0, pp = 0.0;
  for (int i = 0; i < n; i++) pd += phi[i] * c->dhat[i];
  for (int i = 0; i < n; i++) pp += phi[i] * phi[i];
  double step = -c->adapt_gain * pd / (pp + 1.0);
  double updated = fmin(fmax(c->mass + step, 0.0), c->max_mass);
  double delta = updated - c->mass;
  c->mass = updated;
  if (delta == 0.0) return HX_OK;
  for (int i = 0; i < n; i++) c->dhat[i] = c->dhat[i] + delta * phi[i];
  use_payload(c);
  terms(c, q, qd, M, b);
  return HX_OK;
}

/* ---- the period ------------------------------------------------------------------------ */

/* PredictorObserver.correct: take the reading, re-predict to now. */
static int correct(hx_ctl* c, const double* q_meas) {
  int n = c->n, rc;
  int refers_to = c->samples - c->delay;
  c->samples += 1;
  if (refers_to >= 0) {
    double* q = c->base;
    double* qd = c->base + n;
    for (int i = 0; i < n; i++) c->err[i] = q_meas[i] - q[i];
    if (c->estimates_d) {
      double M[HX_NMAX * HX_NMAX], b[HX_NMAX];
      terms(c, q, qd, M, b);
      for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += M[i * n + j] * (c->la[j] * c->err[j]);
        c->dhat[i] = c->dhat[i] + s;
      }
    }
    for (int i = 0; i < n; i++) {
      q[i] = q[i] + c->lq[i] * c->err[i];
      qd[i] = qd[i] + c->lv[i] * c->err[i];
    }
  }
  double state[3 * HX_NMAX], next[3 * HX_NMAX];
  memcpy(state, c->base, 3 * n * sizeof(double));
  c->has_next = 0;
  for (int k = 0; k < c->npending; k++) {
    rc = advance(c, state, c->pending + k * n, next, NULL, NULL);
    if (rc) return rc;
    memcpy(state, next, 3 * n * sizeof(double));
    if (k == 0) {
      memcpy(c->next_base, state, 3 * n * sizeof(double));
      c->has_next = 1;
    }
  }
  memcpy(c->now, state, 3 * n * sizeof(double));
  return HX_OK;
}

/* PredictorObserver.predict: the command sent now. */
static int predict(hx_ctl* c, const double* command) {
  int n = c->n;
  memcpy(c->pending + c->npending * n, command, n * sizeof(double));
  c->npending += 1;
  if (c->npending > c->delay) {
    double first[HX_NMAX];
    memcpy(first, c->pending, n * sizeof(double));
    memmove(c->pending, c->pending + n, (c->npending - 1) * n * sizeof(double));
    c->npending -= 1;
    if (c->has_next) {
      memcpy(c->base, c->next_base, 3 * n * sizeof(double));
    } else {
      double out[3 * HX_NMAX];
      int rc = advance(c, c->base, first, out, NULL, NULL);
      if (rc) return rc;
      memcpy(c->base, out, 3 * n * sizeof(double));
    }
    c->has_next = 0;
  }
  return HX_OK;
}

/* The drive command of a joint torque (ObserverController._command), not clipped. */
static double command_of(const hx_ctl* c, double tau_now, double tau) {
  if (c->invert_lag) return (tau - c->alpha * tau_now) / (c->gain * (1.0 - c->alpha));
  return tau / c->gain;
}

/* MRCController._law */
static void law(const hx_ctl* c, const double* M, const double* b, const double* q,
                const double* qd, const double* q_ref, const double* qd_ref,
                const double* qdd_ref, double* tau) {
  int n = c->n;
  double v[HX_NMAX];
  for (int i = 0; i < n; i++) {
    double e = q_ref[i] - q[i], ed = qd_ref[i] - qd[i];
    v[i] = qdd_ref[i] + c->kp[i] * e + c->kd[i] * ed;
  }
  for (int i = 0; i < n; i++) {
    double s = 0.0;
    for (int j = 0; j < n; j++) s += M[i * n + j] * v[j];
    tau[i] = s + b[i] - c->dhat[i];
  }
}

/* MRCController._law_ahead; M and b are the model's at the estimate now. */
static int law_ahead(hx_ctl* c, double* tau, const double* M, const double* b,
                     const double* q_ref, const double* qd_ref, const double* qdd_ref) {
  int n = c->n, rc;
  double T = c->T;
  const double* tau_now = c->now + 2 * n;
  double c0[HX_NMAX], held[HX_NMAX], ahead[3 * HX_NMAX];
  for (int i = 0; i < n; i++) {
    c0[i] = command_of(c, tau_now[i], tau[i]);
    held[i] = clip(c0[i], -c->torque_limit[i], c->torque_limit[i]);
  }
  rc = advance(c, c->now, held, ahead, M, b);
  if (rc) return rc;
  double M1[HX_NMAX * HX_NMAX], b1[HX_NMAX], q_ref1[HX_NMAX], qd_ref1[HX_NMAX],
      tau0[HX_NMAX];
  terms(c, ahead, ahead + n, M1, b1);
  for (int i = 0; i < n; i++) {
    q_ref1[i] = q_ref[i] + T * qd_ref[i] + 0.5 * T * T * qdd_ref[i];
    qd_ref1[i] = qd_ref[i] + T * qdd_ref[i];
  }
  law(c, M1, b1, ahead, ahead + n, q_ref1, qd_ref1, qdd_ref, tau0);
  double alpha = c->invert_lag ? c->alpha : 0.0;
  double scale = c->gain * (1.0 - alpha);
  /* G = -M diag(v) M^-1 k: Minv by solving M X = I */
  double A[HX_NMAX * HX_NMAX], Minv[HX_NMAX * HX_NMAX], G[HX_NMAX * HX_NMAX];
  memcpy(A, M, n * n * sizeof(double));
  memset(Minv, 0, n * n * sizeof(double));
  for (int i = 0; i < n; i++) Minv[i * n + i] = 1.0;
  if (solve(n, A, Minv, n)) return HX_SINGULAR;
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) {
        double v = c->kp[k] * c->s_q + c->kd[k] * c->s_v;
        s += (-M[i * n + k] * v) * Minv[k * n + j];
      }
      G[i * n + j] = s * c->gain;
    }
  }
  double rhs[HX_NMAX], lagged[HX_NMAX];
  for (int i = 0; i < n; i++) {
    lagged[i] = alpha * tau_now[i];
    double s = 0.0;
    for (int j = 0; j < n; j++) s += G[i * n + j] * c0[j];
    rhs[i] = tau0[i] - s - lagged[i];
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) A[i * n + j] = (i == j ? scale : 0.0) - G[i * n + j];
  if (solve(n, A, rhs, 1)) return HX_SINGULAR;
  for (int i = 0; i < n; i++) tau[i] = scale * rhs[i] + lagged[i];
  return HX_OK;
}

/* ObserverController._step_out with the predictor: the clipped command, recorded. */
static int step_out(hx_ctl* c, const double* tau, double* command) {
  int n = c->n;
  const double* tau_now = c->now + 2 * n;
  for (int i = 0; i < n; i++) {
    double raw = command_of(c, tau_now[i], tau[i]);
    double lim = c->limit[i];
    c->saturated[i] = fabs(raw) > lim ? 1.0 : 0.0;
    command[i] = clip(raw, -lim, lim);
  }
  return predict(c, command);
}

/* One control period: reading and reference in, the command (n) out.
 * inputs: q_meas, q_ref, qd_ref, qdd_ref, each n, one after the other. */
HX_EXPORT int hydroarm_ctl_step(hx_ctl* c, const double* inputs, double* command) {
  int n = c->n, rc;
  if (!finite_all(inputs, 4 * n)) return HX_BADINPUT;
  const double* q_meas = inputs;
  const double* q_ref = inputs + n;
  const double* qd_ref = inputs + 2 * n;
  const double* qdd_ref = inputs + 3 * n;
  rc = correct(c, q_meas);
  if (rc) return rc;
  memcpy(c->estimate, c->now, 2 * n * sizeof(double));
  const double* q = c->estimate;
  const double* qd = c->estimate + n;
  double M[HX_NMAX * HX_NMAX], b[HX_NMAX], tau[HX_NMAX];
  if (!c->pid) {
    rc = model_terms(c, M, b);
    if (rc) return rc;
    law(c, M, b, q, qd, q_ref, qd_ref, qdd_ref, tau);
    if (c->predict_law) {
      rc = law_ahead(c, tau, M, b, q_ref, qd_ref, qdd_ref);
      if (rc) return rc;
    }
  } else {
    if (c->adapt) {
      rc = model_terms(c, M, b);
      if (rc) return rc;
    }
    for (int i = 0; i < n; i++) {
      double e = q_ref[i] - q[i], ed = qd_ref[i] - qd[i];
      int grow = c->anti_windup ? !(c->saturated[i] != 0.0) : 1;
      c->integral[i] = c->integral[i] + (grow ? e * c->T : 0.0);
      tau[i] = c->kd[i] * ed + c->kp[i] * e + c->ki[i] * c->integral[i];
    }
  }
  rc = step_out(c, tau, command);
  if (rc) return rc;
  return finite_all(command, n) ? HX_OK : HX_DIVERGED;
}

/* The size of the context, for the binding's layout check. */
HX_EXPORT int hydroarm_ctl_size(void) { return (int)sizeof(hx_ctl); }
