from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..types import UNSET, Unset

T = TypeVar("T", bound="Selection")


@_attrs_define
class Selection:
    """A filter: every field given must hold (and within a list, any value). Every value named must
    occur in the parent, so a typo is an error rather than an empty dataset.

        Attributes:
            categories (list[str] | None | Unset): Object categories (ball, box, can, bottle, produce, cup, bowl, other).
            envs (list[int] | None | Unset): Environment ids.
            iterations (list[int] | None | Unset): Flywheel iterations stamped on the trajectories.
            max_length (int | None | Unset): Longest length kept, control steps.
            min_length (int | None | Unset): Shortest length kept, control steps.
            objects (list[str] | None | Unset): Object ids (`tennis_ball`, `u3_mug`).
            poses (list[int] | None | Unset): Pose ids.
            sources (list[str] | None | Unset): Trajectory sources (`augmented`, `rollout`, …).
            success (bool | None | Unset): The success test's verdict.
            task (None | str | Unset): grasp, pour, lift or handover (a dataset holds one task).
    """

    categories: list[str] | None | Unset = UNSET
    envs: list[int] | None | Unset = UNSET
    iterations: list[int] | None | Unset = UNSET
    max_length: int | None | Unset = UNSET
    min_length: int | None | Unset = UNSET
    objects: list[str] | None | Unset = UNSET
    poses: list[int] | None | Unset = UNSET
    sources: list[str] | None | Unset = UNSET
    success: bool | None | Unset = UNSET
    task: None | str | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        categories: list[str] | None | Unset
        if isinstance(self.categories, Unset):
            categories = UNSET
        elif isinstance(self.categories, list):
            categories = self.categories

        else:
            categories = self.categories

        envs: list[int] | None | Unset
        if isinstance(self.envs, Unset):
            envs = UNSET
        elif isinstance(self.envs, list):
            envs = self.envs

        else:
            envs = self.envs

        iterations: list[int] | None | Unset
        if isinstance(self.iterations, Unset):
            iterations = UNSET
        elif isinstance(self.iterations, list):
            iterations = self.iterations

        else:
            iterations = self.iterations

        max_length: int | None | Unset
        if isinstance(self.max_length, Unset):
            max_length = UNSET
        else:
            max_length = self.max_length

        min_length: int | None | Unset
        if isinstance(self.min_length, Unset):
            min_length = UNSET
        else:
            min_length = self.min_length

        objects: list[str] | None | Unset
        if isinstance(self.objects, Unset):
            objects = UNSET
        elif isinstance(self.objects, list):
            objects = self.objects

        else:
            objects = self.objects

        poses: list[int] | None | Unset
        if isinstance(self.poses, Unset):
            poses = UNSET
        elif isinstance(self.poses, list):
            poses = self.poses

        else:
            poses = self.poses

        sources: list[str] | None | Unset
        if isinstance(self.sources, Unset):
            sources = UNSET
        elif isinstance(self.sources, list):
            sources = self.sources

        else:
            sources = self.sources

        success: bool | None | Unset
        if isinstance(self.success, Unset):
            success = UNSET
        else:
            success = self.success

        task: None | str | Unset
        if isinstance(self.task, Unset):
            task = UNSET
        else:
            task = self.task

        field_dict: dict[str, Any] = {}

        field_dict.update({})
        if categories is not UNSET:
            field_dict["categories"] = categories
        if envs is not UNSET:
            field_dict["envs"] = envs
        if iterations is not UNSET:
            field_dict["iterations"] = iterations
        if max_length is not UNSET:
            field_dict["max_length"] = max_length
        if min_length is not UNSET:
            field_dict["min_length"] = min_length
        if objects is not UNSET:
            field_dict["objects"] = objects
        if poses is not UNSET:
            field_dict["poses"] = poses
        if sources is not UNSET:
            field_dict["sources"] = sources
        if success is not UNSET:
            field_dict["success"] = success
        if task is not UNSET:
            field_dict["task"] = task

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)

        def _parse_categories(data: object) -> list[str] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                categories_type_0 = cast(list[str], data)

                return categories_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[str] | None | Unset, data)

        categories = _parse_categories(d.pop("categories", UNSET))

        def _parse_envs(data: object) -> list[int] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                envs_type_0 = cast(list[int], data)

                return envs_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[int] | None | Unset, data)

        envs = _parse_envs(d.pop("envs", UNSET))

        def _parse_iterations(data: object) -> list[int] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                iterations_type_0 = cast(list[int], data)

                return iterations_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[int] | None | Unset, data)

        iterations = _parse_iterations(d.pop("iterations", UNSET))

        def _parse_max_length(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_length = _parse_max_length(d.pop("max_length", UNSET))

        def _parse_min_length(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        min_length = _parse_min_length(d.pop("min_length", UNSET))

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

        def _parse_poses(data: object) -> list[int] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                poses_type_0 = cast(list[int], data)

                return poses_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[int] | None | Unset, data)

        poses = _parse_poses(d.pop("poses", UNSET))

        def _parse_sources(data: object) -> list[str] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                sources_type_0 = cast(list[str], data)

                return sources_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[str] | None | Unset, data)

        sources = _parse_sources(d.pop("sources", UNSET))

        def _parse_success(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        success = _parse_success(d.pop("success", UNSET))

        def _parse_task(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        task = _parse_task(d.pop("task", UNSET))

        selection = cls(
            categories=categories,
            envs=envs,
            iterations=iterations,
            max_length=max_length,
            min_length=min_length,
            objects=objects,
            poses=poses,
            sources=sources,
            success=success,
            task=task,
        )

        return selection
