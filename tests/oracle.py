"""A plain, one-run reference loop: the test oracle for the compiled engine.

Everything here is written again, as simply as possible and in pure Python: the random
stream, the teacher's policy and the four paper learners. Only the per-run setup (start
states, signal meanings, stream seeds) is taken from the engine's ``deal_runs``.
"""

from __future__ import annotations

MASK = (1 << 64) - 1


class Stream:
    """splitmix64, in Python integers."""

    def __init__(self, state: int) -> None:
        self.state = int(state)

    def uniform(self) -> float:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        return (z >> 11) * 2.0**-53

    def below(self, n: int) -> int:
        return min(int(self.uniform() * n), n - 1)


def greedy(row: list[float], stream: Stream) -> int:
    best = max(row)
    ties = [i for i, v in enumerate(row) if v == best]
    return ties[0] if len(ties) == 1 else ties[stream.below(len(ties))]


def reference_run(
    task, learner: str, settings: dict, teacher, setup, run: int, intended, n_trials: int
):
    """Simulate run ``run`` step by step; return its steps as tuples and the learned Q count.

    Each step is (trial, state, guidance, recalled, action, intended, feedback, reward, outcome).
    """
    stream = Stream(setup.streams[run])
    signal_of = setup.signal_tables[run].tolist()
    n_s, n_a = task.n_states, task.n_actions
    uses_guidance = learner in ("svfb", "svrl")
    uses_feedback = learner in ("svfb", "fb")
    n_g = teacher.n_signals(n_a) if uses_guidance else 0
    alpha, init = settings["alpha"], settings["initial_value"]
    gamma = settings.get("gamma", 0.0)
    epsilon, decay = settings.get("epsilon", 0.0), settings.get("epsilon_decay", 0.0)
    task_q = [[init] * n_a for _ in range(n_s)]
    teach_q = [[init] * n_a for _ in range(max(n_g, 1))]
    counts = [[0] * max(n_g, 1) for _ in range(n_s)]
    recalled = [-1] * n_s
    guided_for = [-1] * n_s
    punished = [False] * n_s
    late_queue = [(False, 0.0)] * 8  # feedback waiting to land, by slot
    feedback_clock = 0
    steps = []
    for trial in range(n_trials):
        w = int(setup.starts[run, trial])
        for step in range(task.time_limit):
            s = int(task.observation[w])
            want = int(intended[s])
            # The teacher decides on guidance.
            given = -1
            if uses_guidance:
                due = (
                    guided_for[s] != want
                    if int(teacher.guidance) == 1
                    else (recalled[s] < 0 or recalled[s] not in signal_of[want])
                )
                guided_for[s] = want
                if due and not (
                    teacher.missing_guidance > 0 and stream.uniform() < teacher.missing_guidance
                ):
                    action_meant = want
                    if teacher.wrong_guidance > 0 and stream.uniform() < teacher.wrong_guidance:
                        action_meant = stream.below(n_a - 1)
                        if action_meant >= want:
                            action_meant += 1
                    k = (
                        stream.below(len(signal_of[action_meant]))
                        if len(signal_of[action_meant]) > 1
                        else 0
                    )
                    given = signal_of[action_meant][k]
            # Algorithm 1, lines 2-8.
            g = -1
            if uses_guidance:
                if given >= 0:
                    counts[s][given] += 1
                    if recalled[s] < 0 or counts[s][given] >= counts[s][recalled[s]]:
                        recalled[s] = given
                g = recalled[s]
                if g >= 0:
                    for a in range(n_a):
                        task_q[s][a] += alpha * (teach_q[g][a] - task_q[s][a])
            # Line 9.
            if learner in ("q-learning", "svrl"):
                if epsilon > 0 and stream.uniform() < epsilon:
                    a = stream.below(n_a)
                else:
                    a = greedy(task_q[s], stream)
                epsilon = max(0.0, epsilon - decay)
            else:
                a = greedy(task_q[s], stream)
            # The world moves.
            k = 0
            if task.next_world.shape[2] > 1:
                u = stream.uniform()
                cumulative = 0.0
                for k in range(task.next_world.shape[2]):
                    cumulative += task.probability[w, a, k]
                    if u < cumulative or k == task.next_world.shape[2] - 1:
                        break
            w_next = int(task.next_world[w, a, k])
            ends = bool(task.terminal[w, a, k])
            goal = float(task.reward[w, a, k])
            # Line 10: the teacher's feedback.
            fb_given, fb = False, 0.0
            if uses_feedback:
                fb_given, fb = True, (1.0 if a == want else -1.0)
                give_rate = (1.0 - teacher.missing_feedback) * (
                    teacher.feedback_decay**trial if teacher.feedback_decay < 1.0 else 1.0
                )
                if give_rate < 1.0 and stream.uniform() >= give_rate:
                    fb_given = False
                if teacher.punish_first_correct and a == want and not punished[s]:
                    punished[s] = True
                    if fb_given:
                        fb = -1.0
                if (
                    fb_given
                    and teacher.wrong_feedback > 0
                    and stream.uniform() < teacher.wrong_feedback
                ):
                    fb = -fb
                if teacher.late_feedback:
                    slot = feedback_clock % teacher.late_feedback
                    feedback_clock += 1
                    (fb_given, fb), late_queue[slot] = late_queue[slot], (fb_given, fb)
            s_next = int(task.observation[w_next])
            # Lines 11-14.
            if learner == "svfb":
                if fb_given:
                    task_q[s][a] += alpha * (fb - task_q[s][a])
                    if g >= 0:
                        teach_q[g][a] += alpha * (fb - teach_q[g][a])
            elif learner == "fb":
                if fb_given:
                    task_q[s][a] += alpha * (fb - task_q[s][a])
            elif learner == "q-learning":
                future = 0.0 if ends else max(task_q[s_next])
                task_q[s][a] += alpha * (goal + gamma * future - task_q[s][a])
            else:  # svrl
                future = 0.0 if ends else max(task_q[s_next])
                task_q[s][a] += alpha * (goal + gamma * future - task_q[s][a])
                if g >= 0:
                    if ends:
                        signal_future = 0.0
                    elif recalled[s_next] >= 0:
                        signal_future = max(teach_q[recalled[s_next]])
                    else:
                        signal_future = max(task_q[s_next])
                    teach_q[g][a] += alpha * (goal + gamma * signal_future - teach_q[g][a])
            if ends:
                outcome = 1 if task.success[w, a, k] else 2
            elif step == task.time_limit - 1:
                outcome = 3
            else:
                outcome = 0
            steps.append((trial, s, given, g, a, want, int(fb) if fb_given else 0, goal, outcome))
            w = w_next
            if ends:
                break
    learned = sum(v != init for row in task_q for v in row)
    return steps, learned
