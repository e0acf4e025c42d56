/* A plain C breadth-first search, the yardstick for the planner's wavefront (bench_planner.py).
 *
 * Same job as glassbot.planner.wavefront: 4-connected BFS from the goal over the cells that are not
 * blocked, int32 step costs, -1 for blocked and unreachable cells. Written the textbook way: row and
 * column queues, bounds checks, one cost array. Compiled with `cc -O2` by the benchmark.
 *
 * The function times itself (CLOCK_MONOTONIC around the initialisation and the search, nothing else)
 * and returns the nanoseconds, so the ctypes call overhead is not counted against C.
 */
#include <stdint.h>
#include <string.h>
#include <time.h>

int64_t bfs(const uint8_t *blocked, int32_t h, int32_t w, int32_t goal_r, int32_t goal_c, int32_t *cost,
            int32_t *queue_r, int32_t *queue_c)
{
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);

    memset(cost, 0xff, (size_t)h * (size_t)w * sizeof(int32_t)); /* every cost -1 */
    int64_t head = 0, tail = 0;
    cost[(int64_t)goal_r * w + goal_c] = 0;
    queue_r[tail] = goal_r;
    queue_c[tail] = goal_c;
    tail++;
    while (head < tail) {
        int32_t r = queue_r[head], c = queue_c[head];
        head++;
        int64_t i = (int64_t)r * w + c;
        int32_t next = cost[i] + 1;
        if (r > 0 && !blocked[i - w] && cost[i - w] < 0) {
            cost[i - w] = next;
            queue_r[tail] = r - 1;
            queue_c[tail] = c;
            tail++;
        }
        if (c > 0 && !blocked[i - 1] && cost[i - 1] < 0) {
            cost[i - 1] = next;
            queue_r[tail] = r;
            queue_c[tail] = c - 1;
            tail++;
        }
        if (c < w - 1 && !blocked[i + 1] && cost[i + 1] < 0) {
            cost[i + 1] = next;
            queue_r[tail] = r;
            queue_c[tail] = c + 1;
            tail++;
        }
        if (r < h - 1 && !blocked[i + w] && cost[i + w] < 0) {
            cost[i + w] = next;
            queue_r[tail] = r + 1;
            queue_c[tail] = c;
            tail++;
        }
    }

    clock_gettime(CLOCK_MONOTONIC, &t1);
    return (int64_t)(t1.tv_sec - t0.tv_sec) * 1000000000 + (t1.tv_nsec - t0.tv_nsec);
}

/* The same search in the planner's layout, for a like-for-like look at the code generation: the grid
 * has a blocked one-cell border (the caller pads it, as the planner's inflation does), so there are
 * no bounds checks; one int32 queue of flat indices; blocked cells marked -2 in the cost array so that
 * "unexplored" is one load; the -2 turned back into -1 at the end. Costs are padded as well.
 */
int64_t bfs_padded(const uint8_t *blocked, int32_t hp, int32_t wp, int32_t goal, int32_t *cost, int32_t *queue)
{
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);

    int64_t n = (int64_t)hp * wp;
    for (int64_t k = 0; k < n; k++)
        cost[k] = blocked[k] ? -2 : -1;
    int64_t head = 0, tail = 0;
    cost[goal] = 0;
    queue[tail++] = goal;
    for (int32_t next = 1; head < tail; next++) { /* one wave per pass, as Algorithm 3 */
        int64_t wave_end = tail;
        while (head < wave_end) {
            int32_t x = queue[head++];
#define VISIT(nb)                 \
    if (cost[nb] == -1) {         \
        cost[nb] = next;          \
        queue[tail++] = (nb);     \
    }
            VISIT(x - wp)
            VISIT(x - 1)
            VISIT(x + 1)
            VISIT(x + wp)
#undef VISIT
        }
    }
    for (int64_t k = 0; k < n; k++)
        if (cost[k] == -2)
            cost[k] = -1;

    clock_gettime(CLOCK_MONOTONIC, &t1);
    return (int64_t)(t1.tv_sec - t0.tv_sec) * 1000000000 + (t1.tv_nsec - t0.tv_nsec);
}
