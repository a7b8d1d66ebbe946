from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.source_select import SourceSelect
from ..types import UNSET, Unset

T = TypeVar("T", bound="AugmentOverrides")


@_attrs_define
class AugmentOverrides:
    """Overrides of an augment preset: the fields of an augment job's `overrides` and the flags of
    `dexfly augment`. Both resolve through `dexfly_augment::AugmentConfig::with_overrides`, so the
    CLI and the service make the same configuration from the same request; `None` keeps the
    preset's value.

        Attributes:
            blend_steps (int | None | Unset):
            envs (int | None | Unset): Use the first K environments (default: all).
            hold_steps (int | None | Unset):
            iteration (int | None | Unset): Flywheel iteration stamped on the trajectories (default 1).
            jitter_xy_m (float | None | Unset):
            jitter_yaw_rad (float | None | Unset):
            keep_failed (bool | None | Unset): Keep every failed attempt's trajectory for the failure browser's replay
                (default: off;
                a failed attempt is then simulated again from its seed and scenario when replayed).
            max_tries (int | None | Unset):
            new_objects (int | None | Unset): The K objects most similar to the first seed's object, excluding it.
            noise_pos_m (float | None | Unset): Action noise σ and object-pose jitter (default: the preset's, as for `dexfly
                augment`).
            noise_rot_rad (float | None | Unset):
            objects (list[str] | None | Unset): Object ids (default: the first seed's object).
            poses (int | None | Unset): Use the first K poses, near → far (default: 10).
            scenarios (int | None | Unset): Scenarios to sample from objects × envs × poses (default: the preset's).
            seed (int | None | Unset): Run seed (default 0).
            select (None | SourceSelect | Unset):
            successes_per_scenario (int | None | Unset):
            target (int | None | Unset): Downsample the kept trajectories to this many.
            threads (int | None | Unset): Simulation threads (default: available parallelism).
    """

    blend_steps: int | None | Unset = UNSET
    envs: int | None | Unset = UNSET
    hold_steps: int | None | Unset = UNSET
    iteration: int | None | Unset = UNSET
    jitter_xy_m: float | None | Unset = UNSET
    jitter_yaw_rad: float | None | Unset = UNSET
    keep_failed: bool | None | Unset = UNSET
    max_tries: int | None | Unset = UNSET
    new_objects: int | None | Unset = UNSET
    noise_pos_m: float | None | Unset = UNSET
    noise_rot_rad: float | None | Unset = UNSET
    objects: list[str] | None | Unset = UNSET
    poses: int | None | Unset = UNSET
    scenarios: int | None | Unset = UNSET
    seed: int | None | Unset = UNSET
    select: None | SourceSelect | Unset = UNSET
    successes_per_scenario: int | None | Unset = UNSET
    target: int | None | Unset = UNSET
    threads: int | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        blend_steps: int | None | Unset
        if isinstance(self.blend_steps, Unset):
            blend_steps = UNSET
        else:
            blend_steps = self.blend_steps

        envs: int | None | Unset
        if isinstance(self.envs, Unset):
            envs = UNSET
        else:
            envs = self.envs

        hold_steps: int | None | Unset
        if isinstance(self.hold_steps, Unset):
            hold_steps = UNSET
        else:
            hold_steps = self.hold_steps

        iteration: int | None | Unset
        if isinstance(self.iteration, Unset):
            iteration = UNSET
        else:
            iteration = self.iteration

        jitter_xy_m: float | None | Unset
        if isinstance(self.jitter_xy_m, Unset):
            jitter_xy_m = UNSET
        else:
            jitter_xy_m = self.jitter_xy_m

        jitter_yaw_rad: float | None | Unset
        if isinstance(self.jitter_yaw_rad, Unset):
            jitter_yaw_rad = UNSET
        else:
            jitter_yaw_rad = self.jitter_yaw_rad

        keep_failed: bool | None | Unset
        if isinstance(self.keep_failed, Unset):
            keep_failed = UNSET
        else:
            keep_failed = self.keep_failed

        max_tries: int | None | Unset
        if isinstance(self.max_tries, Unset):
            max_tries = UNSET
        else:
            max_tries = self.max_tries

        new_objects: int | None | Unset
        if isinstance(self.new_objects, Unset):
            new_objects = UNSET
        else:
            new_objects = self.new_objects

        noise_pos_m: float | None | Unset
        if isinstance(self.noise_pos_m, Unset):
            noise_pos_m = UNSET
        else:
            noise_pos_m = self.noise_pos_m

        noise_rot_rad: float | None | Unset
        if isinstance(self.noise_rot_rad, Unset):
            noise_rot_rad = UNSET
        else:
            noise_rot_rad = self.noise_rot_rad

        objects: list[str] | None | Unset
        if isinstance(self.objects, Unset):
            objects = UNSET
        elif isinstance(self.objects, list):
            objects = self.objects

        else:
            objects = self.objects

        poses: int | None | Unset
        if isinstance(self.poses, Unset):
            poses = UNSET
        else:
            poses = self.poses

        scenarios: int | None | Unset
        if isinstance(self.scenarios, Unset):
            scenarios = UNSET
        else:
            scenarios = self.scenarios

        seed: int | None | Unset
        if isinstance(self.seed, Unset):
            seed = UNSET
        else:
            seed = self.seed

        select: None | str | Unset
        if isinstance(self.select, Unset):
            select = UNSET
        elif isinstance(self.select, SourceSelect):
            select = self.select.value
        else:
            select = self.select

        successes_per_scenario: int | None | Unset
        if isinstance(self.successes_per_scenario, Unset):
            successes_per_scenario = UNSET
        else:
            successes_per_scenario = self.successes_per_scenario

        target: int | None | Unset
        if isinstance(self.target, Unset):
            target = UNSET
        else:
            target = self.target

        threads: int | None | Unset
        if isinstance(self.threads, Unset):
            threads = UNSET
        else:
            threads = self.threads

        field_dict: dict[str, Any] = {}

        field_dict.update({})
        if blend_steps is not UNSET:
            field_dict["blend_steps"] = blend_steps
        if envs is not UNSET:
            field_dict["envs"] = envs
        if hold_steps is not UNSET:
            field_dict["hold_steps"] = hold_steps
        if iteration is not UNSET:
            field_dict["iteration"] = iteration
        if jitter_xy_m is not UNSET:
            field_dict["jitter_xy_m"] = jitter_xy_m
        if jitter_yaw_rad is not UNSET:
            field_dict["jitter_yaw_rad"] = jitter_yaw_rad
        if keep_failed is not UNSET:
            field_dict["keep_failed"] = keep_failed
        if max_tries is not UNSET:
            field_dict["max_tries"] = max_tries
        if new_objects is not UNSET:
            field_dict["new_objects"] = new_objects
        if noise_pos_m is not UNSET:
            field_dict["noise_pos_m"] = noise_pos_m
        if noise_rot_rad is not UNSET:
            field_dict["noise_rot_rad"] = noise_rot_rad
        if objects is not UNSET:
            field_dict["objects"] = objects
        if poses is not UNSET:
            field_dict["poses"] = poses
        if scenarios is not UNSET:
            field_dict["scenarios"] = scenarios
        if seed is not UNSET:
            field_dict["seed"] = seed
        if select is not UNSET:
            field_dict["select"] = select
        if successes_per_scenario is not UNSET:
            field_dict["successes_per_scenario"] = successes_per_scenario
        if target is not UNSET:
            field_dict["target"] = target
        if threads is not UNSET:
            field_dict["threads"] = threads

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)

        def _parse_blend_steps(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        blend_steps = _parse_blend_steps(d.pop("blend_steps", UNSET))

        def _parse_envs(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        envs = _parse_envs(d.pop("envs", UNSET))

        def _parse_hold_steps(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        hold_steps = _parse_hold_steps(d.pop("hold_steps", UNSET))

        def _parse_iteration(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        iteration = _parse_iteration(d.pop("iteration", UNSET))

        def _parse_jitter_xy_m(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        jitter_xy_m = _parse_jitter_xy_m(d.pop("jitter_xy_m", UNSET))

        def _parse_jitter_yaw_rad(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        jitter_yaw_rad = _parse_jitter_yaw_rad(d.pop("jitter_yaw_rad", UNSET))

        def _parse_keep_failed(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        keep_failed = _parse_keep_failed(d.pop("keep_failed", UNSET))

        def _parse_max_tries(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_tries = _parse_max_tries(d.pop("max_tries", UNSET))

        def _parse_new_objects(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        new_objects = _parse_new_objects(d.pop("new_objects", UNSET))

        def _parse_noise_pos_m(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        noise_pos_m = _parse_noise_pos_m(d.pop("noise_pos_m", UNSET))

        def _parse_noise_rot_rad(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        noise_rot_rad = _parse_noise_rot_rad(d.pop("noise_rot_rad", UNSET))

        def _parse_objects(data: object) -> list[str] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                objects_type_0 = cast(list[str], data)

                return objects_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[str] | None | Unset, data)

        objects = _parse_objects(d.pop("objects", UNSET))

        def _parse_poses(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        poses = _parse_poses(d.pop("poses", UNSET))

        def _parse_scenarios(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        scenarios = _parse_scenarios(d.pop("scenarios", UNSET))

        def _parse_seed(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        seed = _parse_seed(d.pop("seed", UNSET))

        def _parse_select(data: object) -> None | SourceSelect | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                select_type_0 = SourceSelect(data)

                return select_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | SourceSelect | Unset, data)

        select = _parse_select(d.pop("select", UNSET))

        def _parse_successes_per_scenario(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        successes_per_scenario = _parse_successes_per_scenario(
            d.pop("successes_per_scenario", UNSET)
        )

        def _parse_target(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        target = _parse_target(d.pop("target", UNSET))

        def _parse_threads(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        threads = _parse_threads(d.pop("threads", UNSET))

        augment_overrides = cls(
            blend_steps=blend_steps,
            envs=envs,
            hold_steps=hold_steps,
            iteration=iteration,
            jitter_xy_m=jitter_xy_m,
            jitter_yaw_rad=jitter_yaw_rad,
            keep_failed=keep_failed,
            max_tries=max_tries,
            new_objects=new_objects,
            noise_pos_m=noise_pos_m,
            noise_rot_rad=noise_rot_rad,
            objects=objects,
            poses=poses,
            scenarios=scenarios,
            seed=seed,
            select=select,
            successes_per_scenario=successes_per_scenario,
            target=target,
            threads=threads,
        )

        return augment_overrides
