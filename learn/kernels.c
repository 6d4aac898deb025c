/* CPU kernels of DG's EdgeConv, compiled at first use by learn/kernels.py.
 *
 * edge_layer: out[i, c] = act(scale[c] * t[i, c] + shift[c]) with t = base + the max over
 *   j < k of b[index[i, j], c], act(y) = y >= 0 ? y : slope y; optionally also t and the
 *   row arg[i, c] = index[i, j] of the max (the first of equal values), for the backward.
 * edge_layer_backward: the gradients of edge_layer's output with respect to base, b, scale
 *   and shift, from those rows (b's gradient added to each arg-max row).
 * nearest_k: each point's k nearest points of its own sample, ranked by |x_j|^2 - 2 x_i.x_j
 *   (the squared distance less |x_i|^2), in ascending order (the first of equal values first).
 * bags_by_row: a stable counting sort of entries by their row, as embedding_bag bags.
 *
 * Plain C on contiguous float32 / int64 arrays; rows (or channels) are split over `threads`
 * pthreads.
 */
#include <pthread.h>
#include <stdint.h>

typedef void (*range_body)(const void *args, int64_t start, int64_t end);

typedef struct {
    range_body body;
    const void *args;
    int64_t start, end;
} range;

static void *run_range(void *p) {
    const range *r = (const range *)p;
    r->body(r->args, r->start, r->end);
    return 0;
}

/* body over [0, size) in `threads` contiguous parts, the last one on the calling thread. */
static void parallel(range_body body, const void *args, int64_t size, int threads) {
    enum { MAX_THREADS = 64 };
    pthread_t ids[MAX_THREADS];
    range parts[MAX_THREADS];
    int started[MAX_THREADS] = {0};
    if (threads > MAX_THREADS) threads = MAX_THREADS;
    if (threads > size) threads = (int)size;
    if (threads < 1) threads = 1;
    for (int t = 0; t < threads; ++t) {
        parts[t] = (range){body, args, size * t / threads, size * (t + 1) / threads};
        if (t + 1 < threads) started[t] = pthread_create(&ids[t], 0, run_range, &parts[t]) == 0;
    }
    run_range(&parts[threads - 1]);
    for (int t = 0; t + 1 < threads; ++t) {
        if (started[t]) pthread_join(ids[t], 0);
        else run_range(&parts[t]); /* no thread: its part runs here */
    }
}

typedef struct {
    const float *base, *b, *scale, *shift;
    const int64_t *index;
    int64_t k, channels;
    float slope;
    float *out, *t;
    int64_t *arg;
} edge_args;

static void edge_rows(const void *p, int64_t start, int64_t end) {
    const edge_args *a = (const edge_args *)p;
    const int64_t C = a->channels;
    for (int64_t i = start; i < end; ++i) {
        const int64_t *nb = a->index + i * a->k;
        float *restrict top = a->out + i * C; /* the max, then the output in place */
        const float *restrict first = a->b + nb[0] * C;
        for (int64_t c = 0; c < C; ++c) top[c] = first[c];
        if (a->arg) {
            int64_t *restrict arg = a->arg + i * C;
            for (int64_t c = 0; c < C; ++c) arg[c] = nb[0];
            for (int64_t j = 1; j < a->k; ++j) {
                const float *restrict v = a->b + nb[j] * C;
                const int64_t row = nb[j];
                for (int64_t c = 0; c < C; ++c) {
                    const int more = v[c] > top[c];
                    top[c] = more ? v[c] : top[c];
                    arg[c] = more ? row : arg[c];
                }
            }
        } else {
            for (int64_t j = 1; j < a->k; ++j) {
                const float *restrict v = a->b + nb[j] * C;
                for (int64_t c = 0; c < C; ++c) top[c] = v[c] > top[c] ? v[c] : top[c];
            }
        }
        const float *restrict base = a->base + i * C;
        if (a->t) {
            float *restrict t = a->t + i * C;
            for (int64_t c = 0; c < C; ++c) t[c] = base[c] + top[c];
        }
        for (int64_t c = 0; c < C; ++c) {
            const float y = a->scale[c] * (base[c] + top[c]) + a->shift[c];
            top[c] = y >= 0.0f ? y : a->slope * y;
        }
    }
}

/* t and arg may be null (eval mode: the output alone). */
void edge_layer(const float *base, const float *b, const int64_t *index, int64_t rows,
                int64_t k, int64_t channels, const float *scale, const float *shift,
                float slope, float *out, float *t, int64_t *arg, int threads) {
    const edge_args a = {base, b, scale, shift, index, k, channels, slope, out, t, arg};
    parallel(edge_rows, &a, rows, threads);
}

typedef struct {
    const float *grad, *out, *t, *scale;
    const int64_t *arg;
    int64_t rows, channels;
    float slope;
    float *grad_base, *grad_b;
    double *grad_scale, *grad_shift;
} backward_args;

/* Channels [start, end) of every row: no two threads touch one (row, channel) of grad_b. */
static void edge_backward_channels(const void *p, int64_t start, int64_t end) {
    const backward_args *a = (const backward_args *)p;
    const int64_t C = a->channels;
    double *restrict sum_scale = a->grad_scale, *restrict sum_shift = a->grad_shift;
    for (int64_t i = 0; i < a->rows; ++i) {
        const int64_t o = i * C;
        const float *restrict grad = a->grad + o, *restrict out = a->out + o;
        const float *restrict t = a->t + o;
        float *restrict grad_base = a->grad_base + o;
        for (int64_t c = start; c < end; ++c) {
            const float g = out[c] > 0.0f ? grad[c] : a->slope * grad[c]; /* as torch's */
            sum_scale[c] += (double)(g * t[c]);
            sum_shift[c] += g;
            grad_base[c] = g * a->scale[c];
        }
        const int64_t *arg = a->arg + o;
        for (int64_t c = start; c < end; ++c) a->grad_b[arg[c] * C + c] += grad_base[c];
    }
}

/* grad_b, grad_scale and grad_shift (float64) must come zeroed; slope >= 0, so out > 0 exactly
   where the pre-activation is (at 0 the gradient takes the slope, as torch's leaky_relu; slope
   0 is ReLU, whose output is 0 wherever the pre-activation is not positive). */
void edge_layer_backward(const float *grad, const float *out, const float *t,
                         const int64_t *arg, const float *scale, int64_t rows,
                         int64_t channels, float slope, float *grad_base, float *grad_b,
                         double *grad_scale, double *grad_shift, int threads) {
    const backward_args a = {grad, out, t, scale, arg, rows, channels, slope,
                             grad_base, grad_b, grad_scale, grad_shift};
    parallel(edge_backward_channels, &a, channels, threads);
}

typedef struct {
    const float *dots, *squares;
    int64_t n, k;
    int64_t *out;
} nearest_args;

static void nearest_rows(const void *p, int64_t start, int64_t end) {
    const nearest_args *a = (const nearest_args *)p;
    enum { MAX_K = 64 };
    float best[MAX_K];
    for (int64_t r = start; r < end; ++r) {
        const float *dots = a->dots + r * a->n;
        const float *squares = a->squares + (r / a->n) * a->n; /* this sample's points */
        int64_t *out = a->out + r * a->k;
        int64_t filled = 0;
        for (int64_t col = 0; col < a->n; ++col) {
            const float v = squares[col] - 2.0f * dots[col];
            if (filled == a->k && !(v < best[filled - 1])) continue;
            int64_t pos = filled < a->k ? filled++ : a->k - 1;
            while (pos > 0 && best[pos - 1] > v) { /* strictly greater: ties keep order */
                best[pos] = best[pos - 1];
                out[pos] = out[pos - 1];
                --pos;
            }
            best[pos] = v;
            out[pos] = col;
        }
    }
}

/* dots (B n, n) the products x_i.x_j within each sample, squares (B n) |x_j|^2; k <= 64 and
   k <= n: checked by the caller. out (B n, k): columns within the sample. */
void nearest_k(const float *dots, const float *squares, int64_t rows, int64_t n, int64_t k,
               int64_t *out, int threads) {
    const nearest_args a = {dots, squares, n, k, out};
    parallel(nearest_rows, &a, rows, threads);
}

/* order (E): the entries sorted by targets[e] in [0, rows), stable; offsets (rows): where each
   row's bag starts in order. */
void bags_by_row(const int64_t *targets, int64_t entries, int64_t rows, int64_t *order,
                 int64_t *offsets) {
    for (int64_t r = 0; r < rows; ++r) offsets[r] = 0;
    for (int64_t e = 0; e < entries; ++e) ++offsets[targets[e]];
    int64_t start = 0;
    for (int64_t r = 0; r < rows; ++r) {
        const int64_t count = offsets[r];
        offsets[r] = start;
        start += count;
    }
    for (int64_t e = 0; e < entries; ++e) order[offsets[targets[e]]++] = e;
    for (int64_t r = rows - 1; r > 0; --r) offsets[r] = offsets[r - 1]; /* back to starts */
    if (rows > 0) offsets[0] = 0;
}
