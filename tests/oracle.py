"""A plain, one-run reference loop: the test oracle for the compiled engine.

Everything here is written again, as simply as possible and in pure Python: the random
stream, the teacher's policy and every registered learner. Only the per-run setup (start
states, signal meanings, stream seeds) is taken from the engine's ``deal_runs``.

A learner's oracle is a :class:`Robot` subclass naming the learners it writes again in
``learners``; writing that class is all a new learner needs here (an alias, such as
TAMER of FB, is checked against its original's).
"""

from __future__ import annotations

import math
from typing import ClassVar

from svfb.learners import LEARNERS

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


def table(n_rows: int, n_columns: int, value: float) -> list[list[float]]:
    return [[value] * n_columns for _ in range(n_rows)]


class Robot:
    """A learner's tables and its three steps; this base keeps the Contingency Model."""

    learners: ClassVar[tuple[str, ...]] = ()
    """The registered learners this class writes again (each subclass names its own)."""

    def __init__(self, settings: dict, n_s: int, n_a: int, n_g: int, meaning: list[int]):
        self.settings = settings
        self.init = settings["initial_value"]
        self.alpha = settings.get("alpha", 0.0)
        self.q = table(n_s, n_a, self.init)
        self.counts = [[0] * max(n_g, 1) for _ in range(n_s)]
        self.recalled_signal = [-1] * n_s
        self.meaning = meaning

    def recalled(self, s: int) -> int:
        return self.recalled_signal[s]

    def count(self, s: int, given: int) -> None:
        """Algorithm 1, line 4: the newest signal wins a tie of counts."""
        if given >= 0:
            self.counts[s][given] += 1
            best = self.recalled_signal[s]
            if best < 0 or self.counts[s][given] >= self.counts[s][best]:
                self.recalled_signal[s] = given

    def perceive(self, s: int, given: int) -> int:
        return -1

    def choose(self, s: int, stream: Stream) -> int:
        return greedy(self.q[s], stream)

    def learn(self, s, g, a, r, has_reward, s_next, ends) -> None:
        if has_reward:
            self.q[s][a] += self.alpha * (r - self.q[s][a])

    def values_learned(self) -> int:
        return sum(v != self.init for row in self.q for v in row)


class CreditedRobot(Robot):
    """FB and SVFB: feedback credited to the step it lands on, or ("auto") to the step each
    candidate delay says, the robot acting on the candidate with the fewest conflicts."""

    def __init__(self, settings, n_s, n_a, n_g, meaning):
        super().__init__(settings, n_s, n_a, n_g, meaning)
        self.teach = table(max(n_g, 1), n_a, self.init)
        self.auto = settings.get("feedback_credit", "none") == "auto"
        window = int(settings.get("credit_window", 1)) if self.auto else 0
        # One Task and Teaching Model per candidate delay d: feedback now is about d steps back.
        self.q_by_delay = [table(n_s, n_a, self.init) for _ in range(window)]
        self.teach_by_delay = [table(max(n_g, 1), n_a, self.init) for _ in range(window)]
        self.last_sign = [{} for _ in range(window)]  # (s, a) -> the sign last credited
        self.conflicts = [0] * window
        self.best = 0
        self.history: list[tuple[int, int, int]] = []  # (s, g, a), newest last
        if window:
            self.q, self.teach = self.q_by_delay[0], self.teach_by_delay[0]

    def transfer(self, q, teach, s, g):
        for a in range(len(q[s])):
            q[s][a] += self.alpha * (teach[g][a] - q[s][a])

    def perceive(self, s, given):
        return -1

    def learn(self, s, g, a, r, has_reward, s_next, ends):
        if not self.auto:
            if has_reward:
                self.q[s][a] += self.alpha * (r - self.q[s][a])
                if g >= 0:
                    self.teach[g][a] += self.alpha * (r - self.teach[g][a])
            return
        self.history.append((s, g, a))
        if not has_reward:
            return
        sign = 1 if r > 0 else -1
        for d in range(len(self.conflicts)):
            if d >= len(self.history):
                continue
            s_d, g_d, a_d = self.history[-1 - d]
            q, teach = self.q_by_delay[d], self.teach_by_delay[d]
            q[s_d][a_d] += self.alpha * (r - q[s_d][a_d])
            if g_d >= 0:
                teach[g_d][a_d] += self.alpha * (r - teach[g_d][a_d])
            if self.last_sign[d].get((s_d, a_d)) == -sign:
                self.conflicts[d] += 1
            self.last_sign[d][(s_d, a_d)] = sign
        self.best = min(range(len(self.conflicts)), key=lambda d: (self.conflicts[d], d))
        self.q, self.teach = self.q_by_delay[self.best], self.teach_by_delay[self.best]


class FB(CreditedRobot):
    learners = ("fb",)


class SVFB(CreditedRobot):
    learners = ("svfb",)

    def perceive(self, s, given):
        self.count(s, given)
        g = self.recalled_signal[s]
        if g >= 0:
            if self.auto:
                for q, teach in zip(self.q_by_delay, self.teach_by_delay, strict=True):
                    self.transfer(q, teach, s, g)
                self.q = self.q_by_delay[self.best]
            else:
                self.transfer(self.q, self.teach, s, g)
        return g


class QLearning(Robot):
    learners = ("q-learning",)

    def __init__(self, settings, n_s, n_a, n_g, meaning):
        super().__init__(settings, n_s, n_a, n_g, meaning)
        self.epsilon = settings["epsilon"]

    def choose(self, s, stream):
        if self.epsilon > 0 and stream.uniform() < self.epsilon:
            a = stream.below(len(self.q[s]))
        else:
            a = greedy(self.q[s], stream)
        self.epsilon = max(0.0, self.epsilon - self.settings["epsilon_decay"])
        return a

    def learn(self, s, g, a, r, has_reward, s_next, ends):
        future = 0.0 if ends else max(self.q[s_next])
        self.q[s][a] += self.alpha * (r + self.settings["gamma"] * future - self.q[s][a])


class SVRL(QLearning):
    learners = ("svrl",)

    def __init__(self, settings, n_s, n_a, n_g, meaning):
        super().__init__(settings, n_s, n_a, n_g, meaning)
        self.teach = table(max(n_g, 1), n_a, self.init)

    def perceive(self, s, given):
        self.count(s, given)
        g = self.recalled_signal[s]
        if g >= 0:
            for a in range(len(self.q[s])):
                self.q[s][a] += self.alpha * (self.teach[g][a] - self.q[s][a])
        return g

    def learn(self, s, g, a, r, has_reward, s_next, ends):
        super().learn(s, g, a, r, has_reward, s_next, ends)
        if g >= 0:
            if ends:
                signal_future = 0.0
            elif self.recalled_signal[s_next] >= 0:
                signal_future = max(self.teach[self.recalled_signal[s_next]])
            else:
                signal_future = max(self.q[s_next])
            gamma = self.settings["gamma"]
            self.teach[g][a] += self.alpha * (r + gamma * signal_future - self.teach[g][a])


class Coach(Robot):
    """q holds the preferences θ; the policy is their softmax."""

    learners = ("coach",)

    def policy_terms(self, s):
        top = max(self.q[s])
        terms = [math.exp(p - top) for p in self.q[s]]
        return terms, sum(terms)

    def choose(self, s, stream):
        terms, total = self.policy_terms(s)
        u = stream.uniform() * total
        cumulative = 0.0
        for a in range(len(terms) - 1):
            cumulative += terms[a]
            if u < cumulative:
                return a
        return len(terms) - 1

    def learn(self, s, g, a, r, has_reward, s_next, ends):
        terms, total = self.policy_terms(s)
        if has_reward:
            for b in range(len(terms)):
                self.q[s][b] += self.alpha * r * ((1.0 if b == a else 0.0) - terms[b] / total)


class Advise(Robot):
    """q holds the feedback labels Δ; advice holds the labels from told signals."""

    learners = ("advise", "advise-guided")

    def __init__(self, settings, n_s, n_a, n_g, meaning):
        super().__init__(settings, n_s, n_a, n_g, meaning)
        self.advice = table(n_s, n_a, 0.0)

    @staticmethod
    def optimal(consistency, delta):
        c = min(max(consistency, 1e-12), 1.0 - 1e-12)
        return 1.0 / (1.0 + math.exp(-delta * math.log(c / (1.0 - c))))

    def perceive(self, s, given):
        self.count(s, given)
        if given >= 0 and self.meaning[given] >= 0:
            self.advice[s][self.meaning[given]] += 1.0
        return self.recalled_signal[s]

    def choose(self, s, stream):
        c, c_g = self.settings["consistency"], self.settings["advice_consistency"]
        scores = [
            self.optimal(c, self.q[s][a]) * self.optimal(c_g, self.advice[s][a])
            for a in range(len(self.q[s]))
        ]
        return greedy(scores, stream)

    def learn(self, s, g, a, r, has_reward, s_next, ends):
        if has_reward:
            self.q[s][a] += 1.0 if r > 0 else -1.0


class Preprogrammed(Robot):
    learners = ("preprogrammed",)

    def perceive(self, s, given):
        self.count(s, given)
        return self.recalled_signal[s]

    def choose(self, s, stream):
        g = self.recalled_signal[s]
        if g >= 0 and self.meaning[g] >= 0 and self.q[s][self.meaning[g]] >= max(self.q[s]):
            return self.meaning[g]
        return greedy(self.q[s], stream)


class AverageFeedback(Robot):
    """The learner of examples/average_feedback_learner.py (registered by its tests)."""

    learners = ("average-feedback",)

    def __init__(self, settings, n_s, n_a, n_g, meaning):
        super().__init__(settings, n_s, n_a, n_g, meaning)
        self.counts_fed = table(n_s, n_a, 0.0)

    def learn(self, s, g, a, r, has_reward, s_next, ends):
        if has_reward:
            self.counts_fed[s][a] += 1.0
            self.q[s][a] += (r - self.q[s][a]) / self.counts_fed[s][a]

    def values_learned(self):
        return sum(n != 0.0 for row in self.counts_fed for n in row)


class _WrittenAgain(dict):
    """Each learner an oracle class writes again, by name; an alias finds its original's."""

    def __missing__(self, learner: str) -> type[Robot]:
        original = LEARNERS[learner].alias_of
        if original is not None and original in self:
            return self[original]
        raise LookupError(
            f"tests/oracle.py writes no oracle of {learner!r}: add a Robot subclass with"
            f" learners = ({learner!r},)"
        )


def _written_again() -> _WrittenAgain:
    found = _WrittenAgain()
    classes = list(Robot.__subclasses__())
    while classes:
        cls = classes.pop(0)
        classes += cls.__subclasses__()
        for name in cls.__dict__.get("learners", ()):
            assert name not in found, f"{name} is written again twice"
            found[name] = cls
    return found


ROBOTS = _written_again()
"""The oracle class of every learner, by name (derived from the classes' ``learners``)."""


def reference_run(
    task, learner: str, settings: dict, teacher, setup, run: int, intended, n_trials: int
):
    """Simulate run ``run`` step by step; return its steps as tuples and the values learned.

    Each step is (trial, state, guidance, recalled, action, intended, feedback, reward, outcome).
    """
    config = LEARNERS[learner]  # only for what the learner takes: feedback, guidance, meanings
    stream = Stream(setup.streams[run])
    signal_of = setup.signal_tables[run].tolist()
    n_s, n_a = task.n_states, task.n_actions
    uses_guidance = config.uses_guidance
    uses_feedback = config.uses_feedback
    n_g = teacher.n_signals(n_a) if uses_guidance else 0
    meaning = [-1] * max(n_g, 1)
    if config.told_signal_meanings:
        for a, signals in enumerate(signal_of):
            for signal in signals:
                meaning[signal] = a
    robot = ROBOTS[learner](settings, n_s, n_a, n_g, meaning)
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
                    else (robot.recalled(s) < 0 or robot.recalled(s) not in signal_of[want])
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
            # Algorithm 1, lines 1-9.
            g = robot.perceive(s, given)
            a = robot.choose(s, stream)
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
            # Lines 10-14.
            reward, has_reward = (fb, fb_given) if uses_feedback else (goal, True)
            robot.learn(s, g, a, reward, has_reward, s_next, ends)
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
    return steps, robot.values_learned()
