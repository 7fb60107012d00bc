"""The numpy critics against a plain numpy reading of the paper's Algorithm 1 and section 2.4.

The reference below is written from the paper, loop by loop, not from the Rust code:

- Algorithm 1: c_0 = rho_0 g_0, z_0 = c_0 phi_0; for t >= 1, z_t = gamma lambda rho_t z_{t-1}
  + c_t phi_t with c_t = rho_t c_{t-1} + g_t (line 7 as printed, "algorithm1") or
  c_t = sum_{k<=t} g_k prod_{m=k}^{t} rho_m = rho_t (c_{t-1} + g_t) (eq. 20, "state");
  A = sum_t z_t (phi_t - gamma rho_{t+1} phi_{t+1})', b = sum_t z_t r_{t+1};
  A = sum_k A^k + delta I, w = A^-1 b (lines 13-14).
- Section 2.4: phi~_t = [psi_t; adv_t] in the trace, phi~_t - gamma [psi_{t+1}; 0] in the
  difference, no rho_{t+1}.
- A terminal episode's last state has value 0: phi_T (and psi_T) count as zero.
- Appendix D: B starts at delta I and B^-1 follows every rank-one update, so after the last
  sample B^-1 = (A + delta I)^-1 and w = B^-1 b.
"""

import itertools

import numpy as np
import pytest

from offnac.critics import Critic, RecursiveCritic

TOL = 1e-10


def trace_weights(rho, g, restart):
    c = np.zeros(len(g))
    for t in range(len(g)):
        if t == 0:
            c[0] = rho[0] * g[0]
        elif restart == "state":
            c[t] = sum(g[k] * np.prod(rho[k : t + 1]) for k in range(t + 1))
        else:
            c[t] = rho[t] * c[t - 1] + g[t]
    return c


def reference_q(trajectories, gamma, lam, restart):
    q = trajectories[0]["features"].shape[1]
    a, b = np.zeros((q, q)), np.zeros(q)
    for tr in trajectories:
        phi, r, rho, g = tr["features"], tr["rewards"], tr["rho"], tr["start_weights"]
        T = len(r)
        phi = phi.copy()
        if tr["end"] == "terminal":
            phi[T] = 0.0
        rho_next = np.append(rho, 1.0)[: T + 1]  # rho_T, unused when terminal
        c = trace_weights(rho, g, restart)
        z = np.zeros(q)
        for t in range(T):
            z = (gamma * lam * rho[t] * z if t > 0 else 0.0) + c[t] * phi[t]
            a += np.outer(z, phi[t] - gamma * rho_next[t + 1] * phi[t + 1])
            b += z * r[t]
    return a, b


def reference_advantage(trajectories, gamma, lam, restart):
    p = trajectories[0]["state_features"].shape[1]
    m = trajectories[0]["advantage_features"].shape[1]
    q = p + m
    a, b = np.zeros((q, q)), np.zeros(q)
    for tr in trajectories:
        psi, adv, r, rho, g = (tr[k] for k in ("state_features", "advantage_features", "rewards", "rho", "start_weights"))
        T = len(r)
        psi = psi.copy()
        if tr["end"] == "terminal":
            psi[T] = 0.0
        c = trace_weights(rho, g, restart)
        z = np.zeros(q)
        for t in range(T):
            current = np.concatenate([psi[t], adv[t]])
            following = np.concatenate([psi[t + 1], np.zeros(m)])
            z = (gamma * lam * rho[t] * z if t > 0 else 0.0) + c[t] * current
            a += np.outer(z, current - gamma * following)
            b += z * r[t]
    return a, b


def random_q_trajectory(rng, q, T, end):
    return {
        "features": rng.normal(size=(T + 1, q)),
        "rewards": rng.normal(size=T),
        "rho": rng.uniform(0.2, 1.8, size=T + 1),
        # A quasi-active start weight at a few steps besides g_0 (eq. 20).
        "start_weights": np.where(rng.random(T) < 0.2, rng.uniform(0, 2, T), 0.0) + np.eye(1, T)[0],
        "end": end,
    }


def random_advantage_trajectory(rng, p, m, T, end):
    return {
        "state_features": rng.normal(size=(T + 1, p)),
        "advantage_features": rng.normal(size=(T, m)),
        "rewards": rng.normal(size=T),
        "rho": rng.uniform(0.2, 1.8, size=T),
        "start_weights": np.where(rng.random(T) < 0.2, rng.uniform(0, 2, T), 0.0) + np.eye(1, T)[0],
        "end": end,
    }


def relative_error(x, y):
    return np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300)


CASES = list(itertools.product(["state", "algorithm1"], ["terminal", "truncated"]))


@pytest.mark.parametrize(("restart", "end"), CASES)
def test_lstdq_equals_algorithm_1(restart, end):
    rng = np.random.default_rng(CASES.index((restart, end)))
    q, gamma, lam, delta = 4, 0.95, 0.8, 1e-3
    trajectories = [random_q_trajectory(rng, q, T, end) for T in (1, 7, 30)]
    critic = Critic(q, gamma=gamma, lam=lam, delta=delta, restart=restart)
    for tr in trajectories:
        critic.add(tr["features"], tr["rewards"], rho=tr["rho"], start_weights=tr["start_weights"], end=end)
    solution = critic.solve()
    a_ref, b_ref = reference_q(trajectories, gamma, lam, restart)
    w_ref = np.linalg.solve(a_ref + delta * np.eye(q), b_ref)
    assert relative_error(solution.A, a_ref) < TOL
    assert relative_error(solution.b, b_ref) < TOL
    assert relative_error(solution.w, w_ref) < TOL
    assert solution.trajectories == 3 and solution.samples == 38
    assert solution.condition >= 1.0


@pytest.mark.parametrize(("restart", "end"), CASES)
def test_lstd_q_equals_section_2_4(restart, end):
    rng = np.random.default_rng(10 + CASES.index((restart, end)))
    p, m, gamma, lam, delta = 3, 2, 0.9, 0.7, 1e-2
    trajectories = [random_advantage_trajectory(rng, p, m, T, end) for T in (2, 9, 25)]
    critic = Critic(p + m, gamma=gamma, lam=lam, delta=delta, restart=restart)
    for tr in trajectories:
        critic.add_advantage(
            tr["state_features"], tr["advantage_features"], tr["rewards"],
            rho=tr["rho"], start_weights=tr["start_weights"], end=end,
        )
    solution = critic.solve()
    a_ref, b_ref = reference_advantage(trajectories, gamma, lam, restart)
    w_ref = np.linalg.solve(a_ref + delta * np.eye(p + m), b_ref)
    assert relative_error(solution.A, a_ref) < TOL
    assert relative_error(solution.b, b_ref) < TOL
    assert relative_error(solution.w, w_ref) < TOL
    v, eta = solution.split(p)
    assert np.array_equal(np.concatenate([v, eta]), solution.w) and len(eta) == m


def test_defaults_are_on_policy_with_g0_one():
    rng = np.random.default_rng(0)
    tr = random_q_trajectory(rng, 3, 12, "truncated")
    tr["rho"], tr["start_weights"] = np.ones(13), np.eye(1, 12)[0]
    got = Critic(3, gamma=0.9, lam=0.5, delta=0.1).add(tr["features"], tr["rewards"]).solve()
    a_ref, b_ref = reference_q([tr], 0.9, 0.5, "state")
    assert relative_error(got.A, a_ref) < TOL and relative_error(got.b, b_ref) < TOL


def test_statistics_add_and_solve_can_be_repeated():
    rng = np.random.default_rng(4)
    trs = [random_q_trajectory(rng, 3, 10, "truncated") for _ in range(2)]
    critic = Critic(3, gamma=0.9, lam=0.9, delta=1e-2)
    critic.add(trs[0]["features"], trs[0]["rewards"], rho=trs[0]["rho"])
    first = critic.solve()
    critic.add(trs[1]["features"], trs[1]["rewards"], rho=trs[1]["rho"])
    both = critic.solve()
    for tr in trs:
        tr["start_weights"] = np.eye(1, 10)[0]
    a_ref, b_ref = reference_q(trs, 0.9, 0.9, "state")
    assert relative_error(both.A, a_ref) < TOL and relative_error(both.b, b_ref) < TOL
    assert first.trajectories == 1 and both.trajectories == 2
    a_stat, b_stat = critic.statistics()
    assert np.array_equal(a_stat, both.A) and np.array_equal(b_stat, both.b)


@pytest.mark.parametrize(("restart", "end"), CASES)
def test_recursive_critic_equals_the_direct_inverse(restart, end):
    rng = np.random.default_rng(20 + CASES.index((restart, end)))
    q, gamma, lam, delta = 4, 0.9, 0.8, 0.5
    trajectories = [random_q_trajectory(rng, q, T, end) for T in (5, 20)]
    critic = RecursiveCritic(q, gamma=gamma, lam=lam, delta=delta, restart=restart)
    for tr in trajectories:
        critic.add(tr["features"], tr["rewards"], rho=tr["rho"], start_weights=tr["start_weights"], end=end)
    a_ref, b_ref = reference_q(trajectories, gamma, lam, restart)
    inverse_ref = np.linalg.inv(a_ref + delta * np.eye(q))
    # 25 rank-one updates on a well-conditioned B: rounding stays far below 1e-10.
    assert relative_error(critic.inverse(), inverse_ref) < TOL
    assert relative_error(critic.b, b_ref) < TOL
    assert relative_error(critic.weights(), inverse_ref @ b_ref) < TOL
    assert critic.updates == 25
    adv = random_advantage_trajectory(rng, 2, 2, 15, end)
    rec = RecursiveCritic(4, gamma=gamma, lam=lam, delta=delta, restart=restart).add_advantage(
        adv["state_features"], adv["advantage_features"], adv["rewards"],
        rho=adv["rho"], start_weights=adv["start_weights"], end=end,
    )
    a_ref, b_ref = reference_advantage([adv], gamma, lam, restart)
    assert relative_error(rec.weights(), np.linalg.solve(a_ref + delta * np.eye(4), b_ref)) < TOL


def test_any_layout_and_real_dtype_gives_the_same_answer():
    rng = np.random.default_rng(9)
    tr = random_q_trajectory(rng, 3, 20, "truncated")
    base = Critic(3, gamma=0.9, lam=0.9, delta=1e-3).add(
        tr["features"], tr["rewards"], rho=tr["rho"], start_weights=tr["start_weights"]
    ).solve()
    wide = np.zeros((21, 6))
    wide[:, ::2] = tr["features"]
    variants = [
        np.asfortranarray(tr["features"]),
        wide[:, ::2],  # a strided view
        tr["features"].tolist(),
    ]
    for features in variants:
        got = Critic(3, gamma=0.9, lam=0.9, delta=1e-3).add(
            features, tr["rewards"][::-1][::-1], rho=list(tr["rho"]), start_weights=tr["start_weights"]
        ).solve()
        assert np.array_equal(got.w, base.w) and np.array_equal(got.A, base.A)
    small = tr["features"].astype(np.float32)
    got = Critic(3, gamma=0.9, lam=0.9, delta=1e-3).add(small, tr["rewards"], rho=tr["rho"], start_weights=tr["start_weights"]).solve()
    a_ref, _ = reference_q([dict(tr, features=small.astype(np.float64))], 0.9, 0.9, "state")
    assert relative_error(got.A, a_ref) < TOL
    integer = Critic(2, gamma=0.5, lam=0.0, delta=1.0).add(np.array([[1, 0], [0, 1]]), [1]).solve()
    assert np.allclose(integer.A, [[1.0, -0.5], [0.0, 0.0]])


def good_q(T=4, q=2):
    rng = np.random.default_rng(1)
    return {"features": rng.normal(size=(T + 1, q)), "rewards": rng.normal(size=T), "rho": np.ones(T + 1), "start_weights": np.eye(1, T)[0]}


def with_entry(array, index, value):
    out = np.array(array, dtype=float)
    out[index] = value
    return out


BAD_Q_INPUTS = {
    "nan feature": dict(features=with_entry(good_q()["features"], (2, 1), np.nan)),
    "infinite reward": dict(rewards=with_entry(good_q()["rewards"], 1, np.inf)),
    "negative rho": dict(rho=with_entry(good_q()["rho"], 3, -0.5)),
    "nan rho": dict(rho=with_entry(good_q()["rho"], 0, np.nan)),
    "negative start weight": dict(start_weights=with_entry(good_q()["start_weights"], 2, -1.0)),
    "rho too short": dict(rho=np.ones(3)),
    "start weights too long": dict(start_weights=np.ones(5)),
    "features one row short": dict(features=np.ones((4, 2))),
    "wrong feature dimension": dict(features=np.ones((5, 3))),
    "empty trajectory": dict(features=np.ones((1, 2)), rewards=np.ones(0), rho=None, start_weights=None),
    "1-D features": dict(features=np.ones(10)),
    "2-D rewards": dict(rewards=np.ones((4, 1))),
    "complex features": dict(features=np.ones((5, 2), dtype=complex)),
    "object rewards": dict(rewards=np.array([1.0, None, 2.0, 3.0], dtype=object)),
    "boolean rho": dict(rho=np.ones(5, dtype=bool)),
    "ragged features": dict(features=[[1.0, 2.0], [3.0]]),
    "unknown end": dict(end="finished"),
}


@pytest.mark.parametrize("case", sorted(BAD_Q_INPUTS))
def test_bad_trajectory_raises_value_error_and_changes_nothing(case):
    inputs = dict(good_q(), end="truncated")
    inputs.update(BAD_Q_INPUTS[case])
    for cls in (Critic, RecursiveCritic):
        critic = cls(2, gamma=0.9, lam=0.5, delta=0.1)
        ok = good_q()
        critic.add(ok["features"], ok["rewards"], rho=ok["rho"])
        before = critic.solve().w if cls is Critic else critic.weights()
        with pytest.raises(ValueError):
            critic.add(inputs["features"], inputs["rewards"], rho=inputs["rho"], start_weights=inputs["start_weights"], end=inputs["end"])
        after = critic.solve().w if cls is Critic else critic.weights()
        assert np.array_equal(before, after)


def test_bad_advantage_trajectory_raises():
    rng = np.random.default_rng(2)
    tr = random_advantage_trajectory(rng, 2, 1, 5, "truncated")
    critic = Critic(3, gamma=0.9, lam=0.5, delta=0.1)
    with pytest.raises(ValueError, match="advantage_features"):
        critic.add_advantage(tr["state_features"], tr["advantage_features"][:4], tr["rewards"])
    with pytest.raises(ValueError, match="rho"):
        critic.add_advantage(tr["state_features"], tr["advantage_features"], tr["rewards"], rho=np.ones(6))
    with pytest.raises(ValueError, match="p \\+ m"):
        critic.add_advantage(tr["state_features"], np.ones((5, 2)), tr["rewards"])
    with pytest.raises(ValueError, match="not finite"):
        critic.add_advantage(with_entry(tr["state_features"], (5, 0), np.inf), tr["advantage_features"], tr["rewards"])


def test_messages_name_the_trajectory_and_step():
    critic = Critic(2, gamma=0.9, lam=0.5, delta=0.1)
    ok = good_q()
    critic.add(ok["features"], ok["rewards"])
    with pytest.raises(ValueError, match=r"trajectory 1, step 3: importance ratio rho = -0.5"):
        critic.add(ok["features"], ok["rewards"], rho=with_entry(ok["rho"], 3, -0.5))


def test_bad_constants_and_solves_raise():
    for kwargs, pattern in [
        (dict(gamma=1.5, lam=0.5), "gamma"),
        (dict(gamma=0.9, lam=-0.1), "lambda"),
        (dict(gamma=0.9, lam=0.5, delta=-1.0), "delta"),
        (dict(gamma=0.9, lam=0.5, delta=float("nan")), "delta"),
        (dict(gamma=0.9, lam=0.5, restart="sometimes"), "restart"),
    ]:
        with pytest.raises(ValueError, match=pattern):
            Critic(2, **kwargs)
        with pytest.raises(ValueError, match=pattern):
            RecursiveCritic(2, **{"delta": 0.1, **kwargs})
    with pytest.raises(ValueError, match="dimension"):
        Critic(0, gamma=0.9, lam=0.5)
    with pytest.raises(ValueError, match="delta"):
        RecursiveCritic(2, gamma=0.9, lam=0.5, delta=0.0)
    # Nothing added and no regulariser: A + delta I = 0 is singular.
    with pytest.raises(ValueError, match="singular"):
        Critic(2, gamma=0.9, lam=0.5, delta=0.0).solve()
    nearly = Critic(2, gamma=0.0, lam=0.0, delta=0.0).add(np.array([[1.0, 1.0], [0.0, 0.0]]), [1.0])
    nearly.add(np.array([[1.0, 1.0 + 1e-9], [0.0, 0.0]]), [1.0])
    with pytest.raises(ValueError, match="ill-conditioned|singular"):
        nearly.solve()
    with pytest.raises(ValueError, match="max_condition"):
        Critic(2, gamma=0.9, lam=0.5, delta=1.0).solve(max_condition=0.5)


def test_trace_overflow_is_refused():
    T = 400
    critic = Critic(1, gamma=1.0, lam=1.0, delta=1.0)
    with pytest.raises(ValueError, match="overflows"):
        critic.add(np.ones((T + 1, 1)), np.zeros(T), rho=np.full(T + 1, 1e3))
