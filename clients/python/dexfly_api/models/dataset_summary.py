from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.dataset_operation_type_0 import DatasetOperationType0
    from ..models.lineage import Lineage
    from ..models.scenario_row import ScenarioRow


T = TypeVar("T", bound="DatasetSummary")


@_attrs_define
class DatasetSummary:
    """A dataset with counts over its trajectory rows.

    Attributes:
        attempts (int): Generation attempts and successes of the producing run.
        config_hash (str):
        configs (int):
        envs (int):
        objects (int): Distinct objects (O), environments (E), poses (P) and (o, e, p) configurations.
        poses (int):
        source (str): augmented, rollout, …
        successes (int):
        task (str):
        created_at (int):
        id (int):
        lineage (Lineage): Where a dataset comes from and what was made of it.
        scenarios (list[ScenarioRow]):
        successful_trajectories (int):
        total_bytes (int):
        trajectories (int):
        job_id (int | None | Unset): The job that produced it; null for a derived dataset.
        operation (DatasetOperationType0 | None | Unset): How a derived dataset was made: the request (`op`, `parents`,
            and the operation's own
            fields; a split's halves add `part`). Null for a dataset a job produced.
    """

    attempts: int
    config_hash: str
    configs: int
    envs: int
    objects: int
    poses: int
    source: str
    successes: int
    task: str
    created_at: int
    id: int
    lineage: Lineage
    scenarios: list[ScenarioRow]
    successful_trajectories: int
    total_bytes: int
    trajectories: int
    job_id: int | None | Unset = UNSET
    operation: DatasetOperationType0 | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.dataset_operation_type_0 import DatasetOperationType0

        attempts = self.attempts

        config_hash = self.config_hash

        configs = self.configs

        envs = self.envs

        objects = self.objects

        poses = self.poses

        source = self.source

        successes = self.successes

        task = self.task

        created_at = self.created_at

        id = self.id

        lineage = self.lineage.to_dict()

        scenarios = []
        for scenarios_item_data in self.scenarios:
            scenarios_item = scenarios_item_data.to_dict()
            scenarios.append(scenarios_item)

        successful_trajectories = self.successful_trajectories

        total_bytes = self.total_bytes

        trajectories = self.trajectories

        job_id: int | None | Unset
        if isinstance(self.job_id, Unset):
            job_id = UNSET
        else:
            job_id = self.job_id

        operation: dict[str, Any] | None | Unset
        if isinstance(self.operation, Unset):
            operation = UNSET
        elif isinstance(self.operation, DatasetOperationType0):
            operation = self.operation.to_dict()
        else:
            operation = self.operation

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "attempts": attempts,
                "config_hash": config_hash,
                "configs": configs,
                "envs": envs,
                "objects": objects,
                "poses": poses,
                "source": source,
                "successes": successes,
                "task": task,
                "created_at": created_at,
                "id": id,
                "lineage": lineage,
                "scenarios": scenarios,
                "successful_trajectories": successful_trajectories,
                "total_bytes": total_bytes,
                "trajectories": trajectories,
            }
        )
        if job_id is not UNSET:
            field_dict["job_id"] = job_id
        if operation is not UNSET:
            field_dict["operation"] = operation

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.dataset_operation_type_0 import DatasetOperationType0
        from ..models.lineage import Lineage
        from ..models.scenario_row import ScenarioRow

        d = dict(src_dict)
        attempts = d.pop("attempts")

        config_hash = d.pop("config_hash")

        configs = d.pop("configs")

        envs = d.pop("envs")

        objects = d.pop("objects")

        poses = d.pop("poses")

        source = d.pop("source")

        successes = d.pop("successes")

        task = d.pop("task")

        created_at = d.pop("created_at")

        id = d.pop("id")

        lineage = Lineage.from_dict(d.pop("lineage"))

        scenarios = []
        _scenarios = d.pop("scenarios")
        for scenarios_item_data in _scenarios:
            scenarios_item = ScenarioRow.from_dict(scenarios_item_data)

            scenarios.append(scenarios_item)

        successful_trajectories = d.pop("successful_trajectories")

        total_bytes = d.pop("total_bytes")

        trajectories = d.pop("trajectories")

        def _parse_job_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        job_id = _parse_job_id(d.pop("job_id", UNSET))

        def _parse_operation(data: object) -> DatasetOperationType0 | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                operation_type_0 = DatasetOperationType0.from_dict(data)

                return operation_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(DatasetOperationType0 | None | Unset, data)

        operation = _parse_operation(d.pop("operation", UNSET))

        dataset_summary = cls(
            attempts=attempts,
            config_hash=config_hash,
            configs=configs,
            envs=envs,
            objects=objects,
            poses=poses,
            source=source,
            successes=successes,
            task=task,
            created_at=created_at,
            id=id,
            lineage=lineage,
            scenarios=scenarios,
            successful_trajectories=successful_trajectories,
            total_bytes=total_bytes,
            trajectories=trajectories,
            job_id=job_id,
            operation=operation,
        )

        dataset_summary.additional_properties = d
        return dataset_summary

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
