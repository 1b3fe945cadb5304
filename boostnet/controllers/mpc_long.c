/* Depth-first search for the long-horizon FCS-MPC (boostnet/controllers/mpc_long.py).
 *
 * One state at a time, the tree of the N moves is searched depth first. A node's two children
 * (OFF, ON) come from the same block maps as the numpy enumeration: ON in closed form from the
 * per-move coefficients, OFF by a port of boostnet.plant.off_block applied to each piece of the
 * block. Every arithmetic expression is written in numpy's order, so that the costs, and with
 * them the decisions, are those of LongHorizonMPC.enumerate. numpy's exp is not libm's (they
 * differ in the last bit now and then), so the decay over whole periods comes from numpy too (a
 * table row): a blocked OFF block then decays v exactly as the ON map does, and the exact ties
 * between such sequences are broken as numpy breaks them. libm is left for the zero search
 * inside one period (and the log that finds the boundary where conduction restarts).
 *
 * Modes: ENUMERATE visits every leaf; BNB prunes with the partial cost, a lower bound of every
 * leaf below it because each stage cost is >= 0 (and fl(a + c) >= a for c >= 0), so both modes
 * return the same sequence: the lowest cost among the feasible leaves, ties to the lowest index.
 *
 * C99 + libm. Built by mpc_long_c.py with -ffp-contract=off: a fused multiply-add would round
 * differently from numpy.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#include <math.h>
#include <stdint.h>
#include <time.h>

/* The arithmetic type. float64 is the expert (the host library, and the Cortex-M4's soft-float
 * build); MPC_LONG_FLOAT32 is the single-precision variant measured on the Cortex-M4's FPU, built
 * with -fsingle-precision-constant and -Werror=double-promotion so that no double is left, and
 * libm's float functions. */
#ifdef MPC_LONG_FLOAT32
typedef float real;
#define sqrt(x) sqrtf(x)
#define fabs(x) fabsf(x)
#define cosh(x) coshf(x)
#define sinh(x) sinhf(x)
#define cos(x) cosf(x)
#define sin(x) sinf(x)
#define exp(x) expf(x)
#define log(x) logf(x)
#define floor(x) floorf(x)
#else
typedef double real;
#endif

/* What Python hands over; arrays are C-contiguous float64 / int64 (checked on the Python side).
 * The layout must match _Problem in mpc_long_c.py. */
typedef struct {
    int64_t B;                  /* scenarios: every per-scenario array has B columns */
    int64_t N;                  /* moves */
    int64_t rows;               /* rows of the OFF table: periods 0..rows-1 */
    int64_t has_limit;          /* i_limit_a given */
    int64_t feedforward;        /* i_ref bias v^2 g / vin instead of i_bias */
    real t_s;
    real w_v, w_i, w_sw;
    real k_a_per_v, i_bias, i_max, i_limit;
    const int64_t *piece_start; /* (N+1,): move j's OFF pieces are piece_len[start[j]:start[j+1]] */
    const int64_t *piece_len;
    const real *on;           /* (N, 3, B): a_i, b_i, a_v of move j's block */
    const real *table;        /* (7, rows, B): off_coeffs at k periods (p11 p12 p21 p22 e1 e2),
                                 * then the DCM decay exp(-g k T / C) */
    const real *l_h, *c_f, *rl, *g, *vin, *vref; /* (B,) */
    const real *move_w;       /* (N,): weight of move j's tracking cost (its length, or 1) */
} Problem;

enum { ENUMERATE = 0, BNB = 1 };

/* One state's search: its scenario's constants and the incumbent. */
typedef struct {
    const Problem *P;
    int64_t c; /* scenario column */
    real l, cf, rl, g, vin, vref;
    int mode;
    int phase;        /* 0: least cost among feasible leaves; 1: least excess (nothing feasible) */
    int found;        /* an incumbent exists */
    real best;      /* its key: cost (phase 0) or max excess (phase 1) */
    int64_t best_idx; /* its sequence index */
    int fb_found;     /* ENUMERATE: the least-excess leaf, seen on the same pass */
    real fb_best;
    int64_t fb_idx;
    int64_t nodes;    /* successor states computed */
} Search;

/* Element (q, k) of the OFF table for this scenario: coefficient q at k periods. */
static inline real tab(const Search *S, int q, int64_t k)
{
    return S->P->table[((int64_t)q * S->P->rows + k) * S->P->B + S->c];
}

/* --- one period's diode turn-off (plant._cosh_sinhc, off_coeffs, _zero_crossing) ------------ */

typedef struct {
    real p11, p12, p21, p22, e1, e2;
} Coeffs;

/* cosh(sqrt(q2) t) and sinh(sqrt(q2) t)/sqrt(q2), with the same small-argument series. */
static void cosh_sinhc(real q2, real t, real *ch, real *sh)
{
    real r = sqrt(fabs(q2));
    real rt = r * t;
    if (q2 > 0.0) {
        *ch = cosh(rt);
        *sh = sinh(rt);
    } else {
        *ch = cos(rt);
        *sh = sin(rt);
    }
    *sh = *sh / (r > 0.0 ? r : 1.0);
    if (rt < 1e-4) { /* cancellation-free, and right at q2 = 0 */
        real q2t2 = q2 * t * t;
        *ch = 1.0 + q2t2 / 2.0 + q2t2 * q2t2 / 24.0;
        *sh = t * (1.0 + q2t2 / 6.0 + q2t2 * q2t2 / 120.0);
    }
}

/* OFF with the diode conducting over t: x' = P x + vin e. */
static Coeffs off_coeffs(const Search *S, real t)
{
    real a = S->rl / S->l, gc = S->g / S->cf;
    real s = -(a + gc) / 2.0, h = (a - gc) / 2.0;
    real q2 = h * h - 1.0 / (S->l * S->cf);
    real ch, sh;
    cosh_sinhc(q2, t, &ch, &sh);
    real es = exp(s * t);
    Coeffs k;
    k.p11 = es * (ch - h * sh);
    k.p12 = es * (-sh / S->l);
    k.p21 = es * (sh / S->cf);
    k.p22 = es * (ch + h * sh);
    real ve = 1.0 / (1.0 + S->rl * S->g);
    real ie = S->g * ve;
    k.e1 = ie - (k.p11 * ie + k.p12 * ve);
    k.e2 = ve - (k.p21 * ie + k.p22 * ve);
    return k;
}

/* The zero of the current inside an OFF interval tau (t = 0 if blocked at the start): the
 * capacitor voltage there, and the time in *t. Secant guess, then bracketed Newton. numpy stops
 * when the whole batch has converged, this when the one state has: the same t to rounding. */
static real zero_crossing(const Search *S, real i0, real v0, real tau, real *t_out)
{
    const real vin = S->vin;
    if (i0 <= 0.0 && v0 >= vin) {
        *t_out = 0.0;
        return v0;
    }
    Coeffs k = off_coeffs(S, tau);
    real i_hi = k.p11 * i0 + k.p12 * v0 + vin * k.e1;
    real denom = i0 - i_hi;
    real t = tau * i0 / (denom > 0.0 ? denom : 1.0);
    t = t < 0.0 ? 0.0 : t;
    t = t > tau ? tau : t;
    real t_lo = 0.0, t_hi = tau;
    for (int it = 0; it < 8; it++) {
        k = off_coeffs(S, t);
        real i_t = k.p11 * i0 + k.p12 * v0 + vin * k.e1;
        real v_t = k.p21 * i0 + k.p22 * v0 + vin * k.e2;
        if (i_t > 0.0)
            t_lo = t;
        if (i_t <= 0.0)
            t_hi = t;
        real didt = (vin - S->rl * i_t - v_t) / S->l;
        real step = didt < 0.0 ? i_t / didt : 0.0;
        real t_new = t - step;
        int bad = t_new < t_lo || t_new > t_hi || didt >= 0.0;
        t = bad ? 0.5 * (t_lo + t_hi) : t_new;
        if (!bad && fabs(step) <= 1e-13 * tau)
            break;
    }
    k = off_coeffs(S, t);
    *t_out = t;
    return k.p21 * i0 + k.p22 * v0 + vin * k.e2;
}

/* --- OFF over n whole periods (plant.off_block for one state) ------------------------------- */

static void off_piece(const Search *S, int64_t n, real i, real v, real *io, real *vo)
{
    const real vin = S->vin, rl = S->rl, t_s = S->P->t_s;
    real i_new = tab(S, 0, n) * i + tab(S, 1, n) * v + vin * tab(S, 4, n);
    real v_new = tab(S, 2, n) * i + tab(S, 3, n) * v + vin * tab(S, 5, n);
    *io = i_new;
    *vo = v_new;
    int blocked = i <= 0.0 && v >= vin;
    /* One extremum at most per block: a dip below zero shows as a negative end current or as
     * a minimum inside (slope negative at the start, positive at the end). */
    int dip = (vin - rl * i - v < 0.0) && (vin - rl * i_new - v_new > 0.0);
    if (!(blocked || i_new < 0.0 || dip))
        return; /* conducting throughout: the affine map is exact */
    /* The first boundary k whose conducting current is negative: period k ends in DCM. */
    int64_t k = 0;
    if (blocked)
        k = 1;
    else
        for (int64_t q = 1; q <= n; q++)
            if (tab(S, 0, q) * i + tab(S, 1, q) * v + vin * tab(S, 4, q) < 0.0) {
                k = q;
                break;
            }
    if (k == 0)
        return; /* only suspected: the current stays >= 0 at every boundary */
    int64_t km = k - 1;
    real i_s = i, v_s = v;
    if (km > 0) {
        i_s = tab(S, 0, km) * i + tab(S, 1, km) * v + vin * tab(S, 4, km);
        v_s = tab(S, 2, km) * i + tab(S, 3, km) * v + vin * tab(S, 5, km);
    }
    real t_z;
    real v_star = zero_crossing(S, i_s, v_s, t_s, &t_z);
    /* _dcm_finish: decay from the zero to boundary k (a whole period when blocked at the start) */
    real v_k = v_star * (t_z == 0.0 ? tab(S, 6, 1) : exp(-S->g * (t_s - t_z) / S->cf));
    /* Blocked at boundary k + j while v >= vin: v(k + j) = v_k exp(-g j T / C). */
    int64_t j = 0;
    if (!(v_k < vin)) {
        real t_hit = S->g > 0.0 ? S->cf / S->g * log(v_k / vin) : INFINITY;
        real x = t_hit / t_s;
        x = x < (real)n ? x : (real)n;
        j = (int64_t)(floor(x) + 1.0);
    }
    int64_t b = k + j < n ? k + j : n; /* conduction restarts at boundary b (n: not in block) */
    real v_b = v_k * tab(S, 6, b - k); /* exp(-g ((b - k) T) / C) */
    if (b < n) { /* from i = 0 for the remaining n - b periods */
        int64_t q = n - b;
        *io = tab(S, 1, q) * v_b + vin * tab(S, 4, q);
        *vo = tab(S, 3, q) * v_b + vin * tab(S, 5, q);
    } else {
        *io = 0.0;
        *vo = v_b;
    }
}

/* --- the search ----------------------------------------------------------------------------- */

/* key < best, ties to the lower index: numpy's argmin over sequence indices. */
static inline int better(real key, int64_t idx, int found, real best, int64_t best_idx)
{
    return !found || key < best || (key == best && idx < best_idx);
}

static void leaf(Search *S, real cost, real exc, int64_t idx)
{
    if (S->phase == 1) {
        if (better(exc, idx, S->found, S->best, S->best_idx)) {
            S->found = 1;
            S->best = exc;
            S->best_idx = idx;
        }
        return;
    }
    if (!(S->P->has_limit && exc > 0.0) && better(cost, idx, S->found, S->best, S->best_idx)) {
        S->found = 1;
        S->best = cost;
        S->best_idx = idx;
    }
    if (S->mode == ENUMERATE && better(exc, idx, S->fb_found, S->fb_best, S->fb_idx)) {
        S->fb_found = 1;
        S->fb_best = exc;
        S->fb_idx = idx;
    }
}

/* Node at depth j (moves 0..j-1 made, the last one u_prev) with its partial cost and running
 * max excess; idx holds the branches taken so far (bit j' = move j'). */
static void visit(Search *S, int64_t j, real i, real v, real cost, real exc, int u_prev,
                  int64_t idx)
{
    const Problem *P = S->P;
    const int64_t B = P->B;
    real ci[2], cv[2], cc[2], ce[2];

    /* Children: OFF over the block's pieces, ON in closed form. */
    ci[0] = i;
    cv[0] = v;
    for (int64_t p = P->piece_start[j]; p < P->piece_start[j + 1]; p++)
        off_piece(S, P->piece_len[p], ci[0], cv[0], &ci[0], &cv[0]);
    const real *on = P->on + j * 3 * B + S->c;
    ci[1] = on[0] * i + S->vin * on[B];
    cv[1] = on[2 * B] * v;
    S->nodes += 2;

    /* Stage costs (numpy's order: w * (d * d), tracking terms, then the switching term). */
    real i_ref = 0.0;
    if (P->w_i != 0.0) {
        real bias = P->feedforward ? v * v * S->g / S->vin : P->i_bias;
        i_ref = P->k_a_per_v * (S->vref - v) + bias;
        i_ref = i_ref > 0.0 ? i_ref : 0.0;
        i_ref = i_ref < P->i_max ? i_ref : P->i_max;
    }
    for (int b = 0; b < 2; b++) {
        real st = 0.0;
        if (P->w_v != 0.0) {
            real d = S->vref - cv[b];
            st = st + P->w_v * (d * d);
        }
        if (P->w_i != 0.0) {
            real d = i_ref - ci[b];
            st = st + P->w_i * (d * d);
        }
        if (P->move_w[j] != 1.0)
            st = st * P->move_w[j];
        if (P->w_sw != 0.0 && j > 0)
            st = st + P->w_sw * (b != u_prev ? 1.0 : 0.0);
        cc[b] = cost + st;
        ce[b] = exc;
        if (P->has_limit) {
            real x = ci[b] - P->i_limit;
            ce[b] = x > exc ? x : exc;
        }
    }

    const int64_t bit = (int64_t)1 << j;
    if (j == P->N - 1) {
        leaf(S, cc[0], ce[0], idx);
        leaf(S, cc[1], ce[1], idx | bit);
        return;
    }
    if (S->mode == ENUMERATE) {
        visit(S, j + 1, ci[0], cv[0], cc[0], ce[0], 0, idx);
        visit(S, j + 1, ci[1], cv[1], cc[1], ce[1], 1, idx | bit);
        return;
    }
    /* Branch and bound: the child with the smaller key first (OFF on ties), then the other
     * unless the incumbent now beats its bound. Equal bounds are kept: a leaf of equal cost
     * and lower index may lie below. */
    const real *key = S->phase == 0 ? cc : ce;
    int first = key[1] < key[0] ? 1 : 0;
    for (int t = 0; t < 2; t++) {
        int b = t == 0 ? first : 1 - first;
        if (S->phase == 0 && P->has_limit && ce[b] > 0.0)
            continue; /* infeasible: the excess can only grow */
        if (S->found && key[b] > S->best)
            continue;
        visit(S, j + 1, ci[b], cv[b], cc[b], ce[b], b, b ? idx | bit : idx);
    }
}

/* One decision: the chosen sequence's index (first move = index & 1), its cost in *cost. */
static int64_t solve(const Problem *P, int64_t c, real i, real v, int mode, real *cost,
                     int64_t *nodes)
{
    Search S = {0};
    S.P = P;
    S.c = c;
    S.l = P->l_h[c];
    S.cf = P->c_f[c];
    S.rl = P->rl[c];
    S.g = P->g[c];
    S.vin = P->vin[c];
    S.vref = P->vref[c];
    S.mode = mode;
    visit(&S, 0, i, v, 0.0, -INFINITY, 0, 0);
    int64_t idx = S.best_idx;
    real best = S.best;
    if (!S.found || !isfinite(S.best)) { /* nothing feasible: the least maximum excess */
        if (mode == ENUMERATE) {
            idx = S.fb_idx;
            best = NAN;
        } else {
            S.phase = 1;
            S.found = 0;
            visit(&S, 0, i, v, 0.0, -INFINITY, 0, 0);
            idx = S.best_idx;
            best = NAN;
        }
    }
    *cost = best;
    *nodes = S.nodes;
    return idx;
}

/* --- entry points (ctypes) ------------------------------------------------------------------ */

/* Decide every state c (scenario column c): index, cost (NaN if infeasible) and nodes. */
void mpc_long_decide(const Problem *P, const real *il, const real *vc, int64_t mode,
                     int64_t *idx, real *cost, int64_t *nodes)
{
    for (int64_t c = 0; c < P->B; c++)
        idx[c] = solve(P, c, il[c], vc[c], (int)mode, &cost[c], &nodes[c]);
}

/* Wall time in ns of `repeat` passes over all states, timed here so that no Python or ctypes
 * overhead is counted; *nodes gets the nodes of one pass. The volatile sink keeps -O2 from
 * dropping the work. */
int64_t mpc_long_time(const Problem *P, const real *il, const real *vc, int64_t mode,
                      int64_t repeat, int64_t *nodes)
{
    volatile real sink = 0.0;
    struct timespec t0, t1;
    int64_t total = 0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int64_t r = 0; r < repeat; r++)
        for (int64_t c = 0; c < P->B; c++) {
            real cost;
            int64_t n;
            int64_t idx = solve(P, c, il[c], vc[c], (int)mode, &cost, &n);
            sink = sink + (real)(idx & 1);
            if (r == 0)
                total += n;
        }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    *nodes = total;
    (void)sink;
    return (int64_t)(t1.tv_sec - t0.tv_sec) * 1000000000 + (int64_t)(t1.tv_nsec - t0.tv_nsec);
}
