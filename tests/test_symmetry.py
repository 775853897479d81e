"""Left-right mirror of observations and actions (agents.symmetry) and its use in training."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

torch = pytest.importorskip("torch")

from tensordict import TensorDict  # noqa: E402

from agents import policy as policy_module  # noqa: E402
from agents import symmetry  # noqa: E402
from agents.export import export_checkpoint  # noqa: E402
from agents.train import train  # noqa: E402
from agents.train_config import TrainConfig  # noqa: E402

ASSET_PATH = Path(__file__).parents[1] / "loco_suite" / "assets" / "a1.xml"
HEIGHTMAP_START = 76
HIP, THIGH, CALF = 0, 1, 2


def batch(n: int = 5, seed: int = 0) -> TensorDict:
    generator = torch.Generator().manual_seed(seed)
    return TensorDict({"policy": torch.randn(n, 268, generator=generator),
                       "privileged": torch.randn(n, 13, generator=generator)}, batch_size=[n])


def test_mirrored_joint_angles_mirror_the_feet_of_the_a1_model():
    # Forward kinematics of our MJCF: the mirrored pose puts FL's foot where FR's was, y negated.
    model = mujoco.MjModel.from_xml_path(str(ASSET_PATH))
    data = mujoco.MjData(model)
    q = np.tile([0.0, 0.67, -1.25], 4) + np.random.default_rng(3).uniform(-0.4, 0.4, 12)

    def feet(angles):
        data.qpos[:] = angles
        mujoco.mj_kinematics(model, data)
        return np.array([data.geom(f"{leg}_foot").xpos for leg in ("FR", "FL", "RR", "RL")])

    q_mirror = symmetry.mirror_actions(torch.as_tensor(q)).numpy()
    np.testing.assert_allclose(feet(q_mirror)[list(symmetry.MIRROR_LEG)] * [1, -1, 1], feet(q),
                               atol=1e-12)
    assert symmetry.MIRROR_LEG == (1, 0, 3, 2)


def test_mirror_is_an_involution_and_moves_each_slot_as_stated():
    obs = batch()
    twice = symmetry.mirror_observations(symmetry.mirror_observations(obs))
    for key in ("policy", "privileged"):
        torch.testing.assert_close(twice[key], obs[key])
    p, m = obs["policy"], symmetry.mirror_observations(obs)["policy"]
    torch.testing.assert_close(m[:, :3], p[:, :3] * torch.tensor([1.0, -1.0, 1.0]))
    torch.testing.assert_close(m[:, 3:8], p[:, 3:8] * torch.tensor([-1.0, 1, -1, 1, -1]))
    fr, fl = 18, 21  # newest joint angles: FR hip, FL hip
    torch.testing.assert_close(m[:, fl + HIP], -p[:, fr + HIP])
    torch.testing.assert_close(m[:, fl + CALF], p[:, fr + CALF])
    torch.testing.assert_close(m[:, 54:58], p[:, [55, 54, 57, 56]])  # reference contacts, row 0
    torch.testing.assert_close(m[:, 74:76], p[:, 74:76] * torch.tensor([1.0, -1.0]))
    heightmap = p[:, HEIGHTMAP_START:].reshape(-1, 16, 12)  # y-major, y ascending
    torch.testing.assert_close(m[:, HEIGHTMAP_START:].reshape(-1, 16, 12), heightmap.flip(1))
    q, mq = obs["privileged"], symmetry.mirror_observations(obs)["privileged"]
    torch.testing.assert_close(mq[:, :8], q[:, [1, 0, 3, 2, 5, 4, 7, 6]])
    torch.testing.assert_close(mq[:, 10], -q[:, 10])  # the lateral target
    torch.testing.assert_close(mq[:, [8, 9, 11, 12]], q[:, [8, 9, 11, 12]])


def test_augment_stacks_originals_then_mirrors_and_rejects_unknown_groups():
    obs, actions = batch(3), torch.randn(3, 12)
    obs_out, actions_out = symmetry.mirror_augment(obs=obs, actions=actions)
    assert obs_out.batch_size == torch.Size([6]) and actions_out.shape == (6, 12)
    torch.testing.assert_close(obs_out["policy"][:3], obs["policy"])
    torch.testing.assert_close(actions_out[3:], symmetry.mirror_actions(actions))
    assert symmetry.mirror_augment(obs=None, actions=actions)[0] is None
    with pytest.raises(ValueError, match="known: \\['policy', 'privileged'\\]"):
        symmetry.mirror_observations(TensorDict({"camera": torch.zeros(2, 4)}, batch_size=[2]))
    with pytest.raises(ValueError, match="268"):
        symmetry.mirror_observations(TensorDict({"policy": torch.zeros(2, 4)}, batch_size=[2]))


def test_mirror_loss_makes_the_policy_more_symmetric(tmp_path):
    config = TrainConfig(task="flat_trot", num_envs=4, num_workers=0, iterations=8,
                         num_steps_per_env=24, distribution="gaussian",
                         mirror_loss_coef=10.0, save_interval=1)
    symmetry_cfg = config.rsl_rl_cfg("t")["algorithm"]["symmetry_cfg"]
    assert symmetry_cfg["mirror_loss_coeff"] == 10.0
    assert not symmetry_cfg["use_data_augmentation"]  # the mirror loss alone
    assert "symmetry_cfg" not in TrainConfig().rsl_rl_cfg("t")["algorithm"]
    train(config, str(tmp_path))
    obs = batch(256, seed=1)["policy"].numpy() * 0.1

    def asymmetry(iteration: int) -> float:
        out_dir = str(tmp_path / f"export_{iteration}")
        export_checkpoint(str(tmp_path / f"model_{iteration}.pt"), out_dir)
        act = policy_module.load(out_dir).vector
        mirrored = symmetry.mirror_observations(
            TensorDict({"policy": torch.as_tensor(obs)}, batch_size=[len(obs)]))["policy"]
        ours = symmetry.mirror_actions(torch.as_tensor(np.stack([act(o) for o in obs])))
        theirs = np.stack([act(o) for o in mirrored.numpy()])
        return float(np.sqrt(np.mean((ours.numpy() - theirs) ** 2)))

    first, last = asymmetry(0), asymmetry(7)
    assert last < 0.8 * first, (first, last)  # measured: 1.21 -> 0.87 rad
    with pytest.raises(ValueError, match="mirror_loss_coef"):
        TrainConfig(mirror_loss_coef=-1.0)


def test_mirror_of_the_policy_vector_with_the_rear_heightmap():
    obs = batch(3)
    rear = torch.randn(3, 64)
    wide = TensorDict({"policy": torch.cat([obs["policy"], rear], dim=-1),
                       "privileged": obs["privileged"]}, batch_size=[3])
    mirrored = symmetry.mirror_observations(wide)["policy"]
    torch.testing.assert_close(mirrored[:, :268], symmetry.mirror_observations(obs)["policy"])
    # the 8 x 8 rear grid, y-major with y ascending, flips over y
    torch.testing.assert_close(mirrored[:, 268:].reshape(-1, 8, 8), rear.reshape(-1, 8, 8).flip(1))
    body = torch.randn(3, 112)
    wide = TensorDict({"policy": torch.cat([obs["policy"], body], dim=-1),
                       "privileged": obs["privileged"]}, batch_size=[3])
    mirrored = symmetry.mirror_observations(wide)["policy"]
    # the 8 x 14 under-body grid flips over y too
    torch.testing.assert_close(mirrored[:, 268:].reshape(-1, 8, 14),
                               body.reshape(-1, 8, 14).flip(1))
    with pytest.raises(ValueError, match="268 or 332 or 380"):
        symmetry.mirror_observations(TensorDict({"policy": torch.zeros(2, 300)}, batch_size=[2]))


@pytest.mark.parametrize("distribution", [
    {"class_name": "BetaDistribution", "action_range": (-0.5, 0.5)},
    {"class_name": "GaussianDistribution", "init_std": 0.3}])
def test_mirror_symmetry_gives_rsl_rl_s_mirror_loss_and_gradient(distribution):
    from types import SimpleNamespace

    from rsl_rl.extensions import Symmetry
    from rsl_rl.models import MLPModel

    obs = batch(64, seed=2)
    torch.manual_seed(0)
    actor = MLPModel(obs, {"actor": ["policy"]}, "actor", 12, hidden_dims=(32, 32),
                     distribution_cfg=distribution)
    cfg = {"env": None, "data_augmentation_func": symmetry.mirror_augment,
           "use_data_augmentation": False, "use_mirror_loss": True, "mirror_loss_coeff": 5.0}
    losses, gradients = [], []
    for extension in (Symmetry(**cfg), symmetry.MirrorSymmetry(**cfg)):
        column = torch.zeros(64, 1)
        mini_batch = SimpleNamespace(observations=obs.clone(), actions=torch.zeros(64, 12),
                                     old_actions_log_prob=column, values=column,
                                     advantages=column, returns=column)
        extension.augment_batch(mini_batch, 64)
        actor.zero_grad()
        actor(mini_batch.observations, stochastic_output=True)  # PPO's forward pass
        loss = extension.compute_loss(actor, mini_batch, 64)
        loss.backward()
        losses.append(loss.detach())
        gradients.append(torch.cat([p.grad.ravel() for p in actor.mlp.parameters()]))
    assert losses[0] > 1e-4  # an untrained actor is lopsided: the check is not vacuous
    torch.testing.assert_close(losses[1], losses[0])
    torch.testing.assert_close(gradients[1], gradients[0])
    with pytest.raises(ValueError, match="augmentation was removed"):
        symmetry.MirrorSymmetry(**{**cfg, "use_data_augmentation": True})


def test_the_mirror_loss_trains_with_mirror_ppo():
    algorithm = TrainConfig(mirror_loss_coef=5.0).rsl_rl_cfg("t")["algorithm"]
    assert algorithm["class_name"] == "agents.symmetry:MirrorPPO"
    assert TrainConfig().rsl_rl_cfg("t")["algorithm"]["class_name"] == "PPO"
