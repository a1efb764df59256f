"""Algorithm 1: exploration-driven representation learning in the non-uniform prior setting.

The one implementation, for the gridworlds and the MuJoCo mazes alike: what
differs between them (what the networks read, the action heads, the walkers, the
evaluation) is a *domain* (:mod:`erl_lite.domains`).

Each update collects one batch with N walkers stepping together, then takes one
A2C step on (pi_hi, pi_low) (Algorithm 1, line 15) and one step on phi for
eq. (6) (line 16). Before a batch every walker is sent back to s0 with
probability ``p_reset`` (the uniform prior instead draws every start uniformly);
then, with probability ``p_rw``, it runs L random walks of c steps (-> D_mu),
else L consecutive skills of c steps (-> D_s).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .agent import a2c_hi_loss, a2c_loss, high_level_rewards, low_level_rewards, scaled_progress_rewards
from .config import ERLConfig, same_run, to_dict
from .domains import Batch, collect, make_domain, sample  # noqa: F401 (re-exported)
from .losses import boredom_loss, representation_loss
from .networks import one_torch_thread
from .ppo import ppo_low_update


def snapshot_points(num_updates: int, num_snapshots: int) -> np.ndarray:
    """[S] updates after which phi is saved: ``num_snapshots`` evenly spaced, the last one included."""
    points = np.linspace(num_updates / num_snapshots, num_updates, num_snapshots).round().astype(int)
    return np.unique(np.clip(points, 1, num_updates))


def check_finite(value: torch.Tensor, name: str, update: int) -> None:
    """Raise a RuntimeError naming the loss and the update if ``value`` is NaN or infinite."""
    if not torch.isfinite(value):
        raise RuntimeError(f"the {name} loss is {value.item()} at update {update}: training diverged "
                           "(check lr, beta and boredom_weight)")


def save_checkpoint(path: Path, state: dict) -> None:
    """Write ``state`` (networks, optimisers, generators, walkers, logs) atomically to ``path``."""
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


class PhaseClock:
    """Adds the seconds since the previous call to ``timings[name]`` (does nothing if ``timings`` is None)."""

    def __init__(self, timings: dict | None):
        self.timings, self.last = timings, time.perf_counter()

    def __call__(self, name: str | None = None) -> None:
        if self.timings is not None:
            now = time.perf_counter()
            if name is not None:
                self.timings[name] = self.timings.get(name, 0.0) + now - self.last
            self.last = now


def skill_returns(phi_d: torch.Tensor, keys: torch.Tensor, teleport: torch.Tensor | None, L: int) -> torch.Tensor:
    """Eq. (3) for B high-level trajectories: ``||phi(s_1^hi) - phi(s_f^hi)||`` for each of the L skills.

    Where a walker was reset to s0 inside the batch (``teleport``), s_f is the last state
    before the first reset: the jump back to s0 is not a distance the skills travelled.

    Args:
        phi_d: [M, d] detached phi table; keys: [B, K+1] rows of it; teleport: [B, K] bool or None.
    Returns:
        [B, L].
    """
    last = keys[:, -1]
    if teleport is not None and bool(teleport.any()):
        K = teleport.shape[1]
        first = torch.where(teleport.any(1), teleport.float().argmax(1), torch.full_like(last, K))
        last = keys.gather(1, first[:, None])[:, 0]
    return high_level_rewards(phi_d[keys[:, 0]], phi_d[last], L)


def skill_cosine(phi_d: torch.Tensor, keys: torch.Tensor, dirs: torch.Tensor, omega: torch.Tensor, c: int) -> float:
    """Mean over the batch's skills of ``cos(delta, phi(s_c) - phi(s_0))``: 1 when every skill ends
    where its direction points in phi, 0 for skills that ignore their direction (eq. (2) on the whole skill).

    Args:
        phi_d: [M, d] phi table; keys: [B, L*c+1] rows; dirs: [B, L] directions; omega: [|Omega|, d].
    """
    if not len(keys):
        return float("nan")
    start, end = keys[:, :-1:c], keys[:, c::c]  # [B, L]
    return float(low_level_rewards(phi_d[start], phi_d[end], omega[dirs]).mean())


@one_torch_thread
def train(cfg: ERLConfig, progress: bool = True, checkpoint: str | os.PathLike | None = None,
          checkpoint_every: int = 200, timings: dict | None = None, threads: int = 1,
          on_checkpoint=None) -> dict:
    """Algorithm 1 for ``cfg.num_updates`` updates.

    Args:
        cfg: the run's config (:class:`~erl_lite.config.ERLConfig`, or
            :class:`~erl_lite.config.MujocoERLConfig` for PointMaze and AntMaze).
        progress: show a tqdm bar.
        checkpoint: a file to save the whole training state to every ``checkpoint_every``
            updates; if it exists when training starts, training resumes from it (and
            ends with the same result as an uninterrupted run). It is deleted at the end.
        timings: if a dict, the seconds spent in each phase (tables, collect, physics,
            a2c, representation, logging) are added to it (``benchmarks/erl_update.py``).
        threads: threads that step the MuJoCo walkers (the result does not depend on it).
        on_checkpoint: called with the update and the result so far (the dict below) after each checkpoint,
            so that a long run's files show where it is (``python -m erl_lite train`` writes them).
    Returns:
        dict with ``embedding`` [n_states, d] float32 (MuJoCo: [M, d] on ``grid_xy`` [M, 2]),
        ``snapshot_updates`` [S] int, ``snapshots`` [S, n_states or M, d] float32,
        ``history`` (a dict every ``cfg.log_every`` updates) and ``metrics`` (the final
        row, plus ``ms_per_update``); MuJoCo adds ``trajectories`` [N, K+1, 2] of the last batch.
    """
    # --- seeding: every random draw below comes from these two generators
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)

    # --- environment, prior, networks
    domain = make_domain(cfg, rng, threads)
    c, L, N = cfg.skill_length, cfg.num_skills, cfg.num_walkers
    phi_net, agent = domain.networks(gen)
    opt_phi = torch.optim.RMSprop(phi_net.parameters(), lr=cfg.lr)
    ppo = getattr(cfg, "low_update", "a2c") == "ppo"  # a departure for the ant (erl_lite.ppo)
    opt_agent = torch.optim.RMSprop(agent.hi_parameters() if ppo else agent.parameters(), lr=cfg.lr)
    opt_low = torch.optim.Adam(agent.low_parameters(), lr=cfg.ppo_lr) if ppo else None
    omega = agent.omega
    boredom_weight = cfg.boredom_weight * cfg.boredom_scale  # beta' of eq. (6), see ERLConfig.boredom_scale
    fall_penalty = getattr(cfg, "fall_penalty", 0.0)
    low_reward = scaled_progress_rewards if getattr(cfg, "low_reward", "cosine") == "scaled" else low_level_rewards
    traj_index = np.arange(L)[:, None] * c + np.arange(c + 1)[None, :]  # [L, c+1]: skill k's steps

    snap_at = snapshot_points(cfg.num_updates, cfg.num_snapshots)
    snapshots, history = [], []
    first, elapsed = 1, 0.0
    checkpoint = Path(checkpoint) if checkpoint is not None else None
    if checkpoint is not None and checkpoint.is_file():  # resume where a killed run stopped
        ck = torch.load(checkpoint, weights_only=False)
        if not same_run(ck["config"], cfg):
            raise ValueError(f"checkpoint {checkpoint} belongs to another config; delete it to start afresh")
        phi_net.load_state_dict(ck["phi"]), agent.load_state_dict(ck["agent"])
        opt_phi.load_state_dict(ck["opt_phi"]), opt_agent.load_state_dict(ck["opt_agent"])
        if opt_low is not None:
            opt_low.load_state_dict(ck["opt_low"])
        rng.bit_generator.state = ck["rng"]
        domain.load_state_dict(ck["domain"])
        snapshots, history = ck["snapshots"], ck["history"]
        first, elapsed = ck["update"] + 1, ck["wall_s"]
    start = time.perf_counter() - elapsed

    def result(update, embedding, snapshots, history, batch) -> dict:
        wall = time.perf_counter() - start
        last_row = history[-1] if update < cfg.num_updates else row
        metrics = dict(last_row, wall_s=wall, **domain.final_metrics(embedding), ms_per_update=1000.0 * wall / update)
        return dict(embedding=embedding, snapshot_updates=snap_at[:len(snapshots)].astype(np.int64),
                    snapshots=np.stack(snapshots).astype(np.float32) if snapshots else np.zeros((0,) + embedding.shape,
                                                                                                   np.float32),
                    history=history, metrics=metrics, **domain.result(batch),
                    networks=dict(phi=phi_net.state_dict(), agent=agent.state_dict()))

    bar = tqdm(range(first, cfg.num_updates + 1), desc=f"ERL {domain.name}", disable=not progress,
               initial=first - 1, total=cfg.num_updates)
    clock = PhaseClock(timings)
    try:
        for update in bar:
            clock()
            # --- prior: reset to s0 with probability p_reset (Algorithm 1, line 5), then mu or skills (6-7)
            domain.next_batch(update, rng)
            is_rw = rng.random(N) < cfg.p_rw

            # --- collect (Algorithm 1, lines 4-14)
            batch = domain.collect(agent, is_rw, rng, clock)
            clock("collect")
            skills = torch.as_tensor(~is_rw)
            keys = torch.as_tensor(batch.keys)
            k_sk, d_sk = keys[skills], torch.as_tensor(batch.dirs)[skills]
            a_sk = torch.as_tensor(batch.actions)[skills]
            tele = None if batch.teleport is None else torch.as_tensor(batch.teleport)

            # --- intrinsic rewards, eq. (2) and eq. (3), from the current phi
            phi = domain.phi_table(phi_net, batch)  # [M, d], with grad for the representation step below
            phi_d = phi.detach()
            r_low = low_reward(phi_d[k_sk[:, :-1]], phi_d[k_sk[:, 1:]],
                               omega[d_sk.repeat_interleave(c, 1)])  # [B_s, K]
            if tele is not None:  # the step across a reset to s0 is a fall, not a move
                r_low = torch.where(tele[skills], torch.full_like(r_low, -fall_penalty), r_low)
            r_hi = cfg.hi_reward_scale * skill_returns(phi_d, k_sk, None if tele is None else tele[skills], L)

            # --- A2C with Monte-Carlo returns (Algorithm 1, line 15)
            info = dict(entropy_hi=float("nan"), entropy_low=float("nan"))
            if len(k_sk):
                if ppo:  # pi_hi: A2C-MC as Algorithm 1; pi_low: PPO epochs on the same batch
                    loss_agent, info = a2c_hi_loss(agent, batch.hi_in[skills], d_sk, r_hi, cfg.entropy_hi,
                                                   cfg.value_coef)
                else:
                    loss_agent, info = a2c_loss(agent, batch.hi_in[skills], batch.low_in[skills], d_sk, a_sk,
                                                r_low, r_hi, cfg.entropy_hi, cfg.entropy_low, cfg.value_coef)
                check_finite(loss_agent, "A2C", update)
                opt_agent.zero_grad(set_to_none=True)
                loss_agent.backward()
                opt_agent.step()
                if ppo:
                    info.update(ppo_low_update(agent, opt_low, batch.low_in[skills], d_sk, a_sk, r_low, cfg, rng))
            if getattr(agent, "low_norm", None) is not None:  # after the step: the batch was read with the old ones
                agent.low_norm.update(batch.low_in)
            clock("a2c")

            # --- representation, eq. (6) on D_mu and D_s (Algorithm 1, line 16)
            sk_traj = k_sk[:, traj_index]  # [B_s, L, c+1] rows of skill k's steps
            if tele is not None:  # a skill that contains a reset is left out of the boredom term
                sk_traj = sk_traj[~tele[skills].view(-1, L, c).any(-1)]
            phi_traj = phi[sk_traj.reshape(-1, c + 1)]  # [B_s * L, c+1, d]
            loss_bored = boredom_loss(phi_traj, cfg.boredom_norm) if len(phi_traj) else torch.zeros(())
            rw = keys[torch.as_tensor(is_rw)]  # [B_rw, K+1]: L consecutive random walks of c steps
            if len(rw):
                u, v = rw[:, :-1].reshape(-1), rw[:, 1:].reshape(-1)
                if tele is not None:  # (u, v) across a reset is not a transition
                    keep = ~tele[torch.as_tensor(is_rw)].reshape(-1)
                    u, v = u[keep], v[keep]
                y = u[torch.as_tensor(rng.permutation(len(u)))]  # (x, y) independent draws from D_mu
                loss_rep = representation_loss(phi[u], phi[v], phi[u], phi[y], phi_traj, cfg.beta,
                                               boredom_weight, cfg.boredom_norm)
            else:
                loss_rep = boredom_weight * loss_bored
            check_finite(loss_rep, "representation", update)
            if phi.requires_grad:  # not when phi is frozen at the position (MujocoERLConfig.representation)
                opt_phi.zero_grad(set_to_none=True)
                loss_rep.backward()
                opt_phi.step()
            clock("representation")

            # --- logging and snapshots
            last = update == cfg.num_updates
            if update % cfg.log_every == 0 or last or update in snap_at:
                embedding = domain.embedding(phi_net)
                if update in snap_at:
                    snapshots.append(embedding)
                if update % cfg.log_every == 0 or last:
                    row = dict(update=update, env_steps=update * N * L * c,
                               **domain.log_row(batch, embedding, r_low, skill_cosine(phi_d, k_sk, d_sk, omega, c)),
                               loss_rep=loss_rep.item(),
                               loss_boredom=loss_bored.item(), entropy_hi=info["entropy_hi"],
                               entropy_low=info["entropy_low"], wall_s=time.perf_counter() - start,
                               **{k: info[k] for k in ("clip_fraction", "approx_kl") if k in info})
                    if update % cfg.log_every == 0:
                        history.append(row)
                    bar.set_postfix(**domain.postfix(row), refresh=False)
            if checkpoint is not None and update % checkpoint_every == 0 and not last:
                save_checkpoint(checkpoint, dict(
                    config=to_dict(cfg), update=update, wall_s=time.perf_counter() - start,
                    phi=phi_net.state_dict(), agent=agent.state_dict(), opt_phi=opt_phi.state_dict(),
                    opt_agent=opt_agent.state_dict(), rng=rng.bit_generator.state,
                    **({} if opt_low is None else dict(opt_low=opt_low.state_dict())),
                    domain=domain.state_dict(), snapshots=list(snapshots), history=list(history)))
                if on_checkpoint is not None:
                    on_checkpoint(update, result(update, domain.embedding(phi_net), snapshots, history, batch))
            clock("logging")
    finally:
        bar.close()
        domain.close()
    if checkpoint is not None and checkpoint.is_file():
        checkpoint.unlink()

    return result(cfg.num_updates, embedding, snapshots, history, batch)


def load_networks(result: dict, num_walkers: int | None = None):
    """The trained phi and (pi_hi, pi_low) of a MuJoCo maze result (``networks`` from :func:`train` or
    ``networks.pt`` from the run's files), with a fresh domain of ``num_walkers`` walkers to run them in.

    Returns:
        (domain, phi_net, agent).
    """
    from . import config as C

    cfg = C.MujocoERLConfig(**{k: v for k, v in result["config"]["config"].items() if k != "type"})
    if num_walkers is not None:
        cfg = C.replace(cfg, num_walkers=num_walkers)
    domain = make_domain(cfg, np.random.default_rng(cfg.seed))
    phi_net, agent = domain.networks(torch.Generator().manual_seed(0))
    phi_net.load_state_dict(result["networks"]["phi"]), agent.load_state_dict(result["networks"]["agent"])
    return domain, phi_net, agent
