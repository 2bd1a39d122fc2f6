/* A plain one-core C loop of SVFB taught by the paper's perfect teacher: the yardstick
 * the benchmarks hold the compiled engine against.
 *
 * It runs over the tables the Python side exports (the task's next_world, cumulative
 * probabilities, rewards, terminal and success flags, observation, the teacher's
 * intended actions) and each run's setup from svfb.engine.deal_runs (stream, start
 * states, signal meanings). It draws from the same splitmix64 streams in the same order
 * as the engine, so its runs are the engine's runs, step for step.
 *
 * Three paths, to price what the engine does around the simulation:
 *   svfb_loop_bare     no record: only each run's length;
 *   svfb_loop_summary  in-loop summary: steps and teaching signals to convergence;
 *   svfb_loop_record   the full step record, into preallocated columns.
 *
 * Built by benchmarks/bench_vs_c.py with the system compiler: cc -O2 -shared -fPIC.
 * Benchmark code only; the library never uses it.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int32_t n_worlds, n_actions, n_outcomes, n_states, n_signals, n_trials, time_limit;
    const int32_t *next_world; /* [W, A, K] */
    const double *cumulative;  /* [W, A, K] running sums of outcome probabilities */
    const double *reward;      /* [W, A, K] goal-based reward */
    const uint8_t *terminal;   /* [W, A, K] */
    const uint8_t *success;    /* [W, A, K] */
    const int32_t *observation; /* [W] perceived state of each world state */
    const int32_t *intended;   /* [S] the teacher's intended action */
    double alpha, initial_value;
} Tables;

typedef struct {
    int32_t *trial, *state;
    int16_t *guidance, *recalled;
    int8_t *action, *intended, *feedback;
    float *reward;
    int8_t *outcome;
    int64_t capacity;
} Columns;

enum { CONTINUES = 0, SUCCEEDED = 1, FAILED = 2, TRUNCATED = 3 };
enum { BARE = 0, SUMMARY = 1, RECORD = 2 };

static inline double uniform(uint64_t *stream) {
    uint64_t z = (*stream += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static inline int below(uint64_t *stream, int n) {
    int k = (int)(uniform(stream) * n);
    return k < n - 1 ? k : n - 1;
}

static inline int argmax_random_ties(const double *values, int n, uint64_t *stream) {
    double best = values[0];
    int count = 1, choice = 0;
    for (int i = 1; i < n; i++) {
        if (values[i] > best) {
            best = values[i];
            count = 1;
            choice = i;
        } else if (values[i] == best) {
            count++;
        }
    }
    if (count > 1) {
        int k = below(stream, count);
        for (int i = 0; i < n; i++) {
            if (values[i] == best) {
                if (k == 0) choice = i;
                k--;
            }
        }
    }
    return choice;
}

typedef struct {
    double *task, *teaching;
    int32_t *counts, *recalled, *guided_for;
} Learner;

/* One run; returns its number of steps, or -1 if the record's columns are full. */
static inline __attribute__((always_inline)) int64_t run_one(
    const int mode, const Tables *tb, Learner *L, uint64_t stream, const int32_t *starts,
    const int32_t *signal_of, Columns *out, int64_t position, double *stc_steps,
    double *stc_signals, int32_t *q_learned) {
    const int S = tb->n_states, A = tb->n_actions, K = tb->n_outcomes;
    const int G = tb->n_signals > 0 ? tb->n_signals : 1;
    const double alpha = tb->alpha;
    for (int i = 0; i < S * A; i++) L->task[i] = tb->initial_value;
    for (int i = 0; i < G * A; i++) L->teaching[i] = tb->initial_value;
    memset(L->counts, 0, sizeof(int32_t) * (size_t)S * G);
    for (int s = 0; s < S; s++) L->recalled[s] = L->guided_for[s] = -1;
    int64_t t = 0, signals = 0, bad_steps = 0, bad_signals = 0;
    int last_bad = -1;
    for (int trial = 0; trial < tb->n_trials; trial++) {
        int w = starts[trial];
        int wrong = 0;
        for (int step = 0; step < tb->time_limit; step++) {
            const int s = tb->observation[w];
            const int wanted = tb->intended[s];
            /* The perfect teacher guides a state the first time it is met. */
            int given = -1;
            if (L->guided_for[s] != wanted) {
                L->guided_for[s] = wanted;
                given = signal_of[wanted];
            }
            /* SVFB, lines 2-8: count the signal, recall the state's, transfer values. */
            double *q = L->task + (size_t)s * A;
            if (given >= 0) {
                int32_t *c = L->counts + (size_t)s * G;
                c[given]++;
                const int best = L->recalled[s];
                if (best < 0 || c[given] >= c[best]) L->recalled[s] = given;
            }
            const int g = L->recalled[s];
            if (g >= 0) {
                const double *h = L->teaching + (size_t)g * A;
                for (int a = 0; a < A; a++) q[a] += alpha * (h[a] - q[a]);
            }
            /* Line 9: greedy. */
            const int a = argmax_random_ties(q, A, &stream);
            const size_t cell = ((size_t)w * A + a) * K;
            int k = 0;
            if (K > 1) {
                const double u = uniform(&stream);
                while (k < K - 1 && u >= tb->cumulative[cell + k]) k++;
            }
            const int w_next = tb->next_world[cell + k];
            const int ends = tb->terminal[cell + k];
            /* Lines 10-14: the feedback is the reward of both models. */
            const double r = a == wanted ? 1.0 : -1.0;
            q[a] += alpha * (r - q[a]);
            if (g >= 0) {
                double *h = L->teaching + (size_t)g * A;
                h[a] += alpha * (r - h[a]);
            }
            if (mode == SUMMARY) {
                wrong |= a != wanted;
                signals += 1 + (given >= 0);
            }
            if (mode == RECORD) {
                const int64_t i = position + t;
                if (i >= out->capacity) return -1;
                out->trial[i] = trial;
                out->state[i] = s;
                out->guidance[i] = (int16_t)given;
                out->recalled[i] = (int16_t)g;
                out->action[i] = (int8_t)a;
                out->intended[i] = (int8_t)wanted;
                out->feedback[i] = (int8_t)r;
                out->reward[i] = (float)tb->reward[cell + k];
                out->outcome[i] = ends ? (tb->success[cell + k] ? SUCCEEDED : FAILED)
                                       : (step == tb->time_limit - 1 ? TRUNCATED : CONTINUES);
            }
            t++;
            w = w_next;
            if (ends) break;
        }
        if (mode == SUMMARY && wrong) {
            last_bad = trial;
            bad_steps = t;
            bad_signals = signals;
        }
    }
    if (mode == SUMMARY) {
        const int converged = last_bad < tb->n_trials - 1;
        *stc_steps = converged ? (double)bad_steps : NAN;
        *stc_signals = converged ? (double)bad_signals : NAN;
    }
    if (mode == RECORD) {
        int32_t learned = 0;
        for (int i = 0; i < S * A; i++) learned += L->task[i] != tb->initial_value;
        *q_learned = learned;
    }
    return t;
}

static int new_learner(const Tables *tb, Learner *L) {
    const size_t S = tb->n_states, A = tb->n_actions, G = tb->n_signals > 0 ? tb->n_signals : 1;
    L->task = malloc(sizeof(double) * S * A);
    L->teaching = malloc(sizeof(double) * G * A);
    L->counts = malloc(sizeof(int32_t) * S * G);
    L->recalled = malloc(sizeof(int32_t) * S);
    L->guided_for = malloc(sizeof(int32_t) * S);
    return L->task && L->teaching && L->counts && L->recalled && L->guided_for;
}

static void free_learner(Learner *L) {
    free(L->task);
    free(L->teaching);
    free(L->counts);
    free(L->recalled);
    free(L->guided_for);
}

/* Every run, no record: out_steps[r] is run r's length. Returns the total, -2 if out of memory. */
int64_t svfb_loop_bare(const Tables *tb, int64_t n_runs, const uint64_t *streams,
                       const int32_t *starts, const int32_t *signal_of, int64_t *out_steps) {
    Learner L;
    if (!new_learner(tb, &L)) return -2;
    int64_t total = 0;
    for (int64_t r = 0; r < n_runs; r++) {
        out_steps[r] = run_one(BARE, tb, &L, streams[r], starts + r * tb->n_trials,
                               signal_of + r * tb->n_actions, NULL, 0, NULL, NULL, NULL);
        total += out_steps[r];
    }
    free_learner(&L);
    return total;
}

/* Every run, with steps and teaching signals up to convergence (NaN: not converged). */
int64_t svfb_loop_summary(const Tables *tb, int64_t n_runs, const uint64_t *streams,
                          const int32_t *starts, const int32_t *signal_of, int64_t *out_steps,
                          double *out_stc, double *out_signals) {
    Learner L;
    if (!new_learner(tb, &L)) return -2;
    int64_t total = 0;
    for (int64_t r = 0; r < n_runs; r++) {
        out_steps[r] = run_one(SUMMARY, tb, &L, streams[r], starts + r * tb->n_trials,
                               signal_of + r * tb->n_actions, NULL, 0, out_stc + r,
                               out_signals + r, NULL);
        total += out_steps[r];
    }
    free_learner(&L);
    return total;
}

/* Every run's steps laid end to end in the columns; -1 if they do not fit. */
int64_t svfb_loop_record(const Tables *tb, int64_t n_runs, const uint64_t *streams,
                         const int32_t *starts, const int32_t *signal_of, int64_t *out_steps,
                         int32_t *out_q_learned, Columns *out) {
    Learner L;
    if (!new_learner(tb, &L)) return -2;
    int64_t total = 0;
    for (int64_t r = 0; r < n_runs; r++) {
        const int64_t t = run_one(RECORD, tb, &L, streams[r], starts + r * tb->n_trials,
                                  signal_of + r * tb->n_actions, out, total, NULL, NULL,
                                  out_q_learned + r);
        if (t < 0) {
            total = -1;
            break;
        }
        out_steps[r] = t;
        total += t;
    }
    free_learner(&L);
    return total;
}
