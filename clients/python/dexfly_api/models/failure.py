from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="Failure")


@_attrs_define
class Failure:
    """A stored failure.

    Attributes:
        created_at (int):
        env_id (int):
        id (int):
        job_id (int):
        kind (str): The success test's condition missed: never_held, lift_short, ball_missed, palms_apart,
            not_lifted, not_released, hold_short or lost_after_success.
        object_id (str):
        pose_id (int):
        reason (str): The same in words, with the numbers ("object lifted 0.12 m of 0.20 m while held").
        replayable (bool): Whether its trajectory is there to replay (kept by the run or simulated again).
        scenario_index (int):
        sim_seed (str): The attempt's simulator seed (decimal).
        source (str): The source demo (A_EP) or policy (rollout) it played.
        stage (str): `augment` (an A_EP attempt) or `rollout`.
        steps (int): Control steps simulated.
        try_index (int):
        iteration (int | None | Unset):
    """

    created_at: int
    env_id: int
    id: int
    job_id: int
    kind: str
    object_id: str
    pose_id: int
    reason: str
    replayable: bool
    scenario_index: int
    sim_seed: str
    source: str
    stage: str
    steps: int
    try_index: int
    iteration: int | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        created_at = self.created_at

        env_id = self.env_id

        id = self.id

        job_id = self.job_id

        kind = self.kind

        object_id = self.object_id

        pose_id = self.pose_id

        reason = self.reason

        replayable = self.replayable

        scenario_index = self.scenario_index

        sim_seed = self.sim_seed

        source = self.source

        stage = self.stage

        steps = self.steps

        try_index = self.try_index

        iteration: int | None | Unset
        if isinstance(self.iteration, Unset):
            iteration = UNSET
        else:
            iteration = self.iteration

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "created_at": created_at,
                "env_id": env_id,
                "id": id,
                "job_id": job_id,
                "kind": kind,
                "object_id": object_id,
                "pose_id": pose_id,
                "reason": reason,
                "replayable": replayable,
                "scenario_index": scenario_index,
                "sim_seed": sim_seed,
                "source": source,
                "stage": stage,
                "steps": steps,
                "try_index": try_index,
            }
        )
        if iteration is not UNSET:
            field_dict["iteration"] = iteration

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        created_at = d.pop("created_at")

        env_id = d.pop("env_id")

        id = d.pop("id")

        job_id = d.pop("job_id")

        kind = d.pop("kind")

        object_id = d.pop("object_id")

        pose_id = d.pop("pose_id")

        reason = d.pop("reason")

        replayable = d.pop("replayable")

        scenario_index = d.pop("scenario_index")

        sim_seed = d.pop("sim_seed")

        source = d.pop("source")

        stage = d.pop("stage")

        steps = d.pop("steps")

        try_index = d.pop("try_index")

        def _parse_iteration(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        iteration = _parse_iteration(d.pop("iteration", UNSET))

        failure = cls(
            created_at=created_at,
            env_id=env_id,
            id=id,
            job_id=job_id,
            kind=kind,
            object_id=object_id,
            pose_id=pose_id,
            reason=reason,
            replayable=replayable,
            scenario_index=scenario_index,
            sim_seed=sim_seed,
            source=source,
            stage=stage,
            steps=steps,
            try_index=try_index,
            iteration=iteration,
        )

        failure.additional_properties = d
        return failure

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> Any:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
