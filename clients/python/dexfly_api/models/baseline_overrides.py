from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.baseline_kind import BaselineKind
from ..types import UNSET, Unset

T = TypeVar("T", bound="BaselineOverrides")


@_attrs_define
class BaselineOverrides:
    """Overrides of a baseline job (`dexfly baseline`); `kind` is required.

    Attributes:
        kind (BaselineKind): The run kinds a baseline job may name: every [`RunKind`] but the flywheel itself.
        iterations (int | None | Unset): Iterations of a loop ablation (default: the preset's).
        objects (list[str] | None | Unset): Uploaded objects to introduce, as in a flywheel job's `objects`: give a
            baseline its
            flywheel run's, so both are scored on the same objects.
        oep_seed (int | None | Unset): Seed of the final `T_OEP` (`dexfly baseline --oep-seed`): give a baseline its
            flywheel
            run's, so both are scored on the same set.
        seed (int | None | Unset): Run seed (default 0).
    """

    kind: BaselineKind
    iterations: int | None | Unset = UNSET
    objects: list[str] | None | Unset = UNSET
    oep_seed: int | None | Unset = UNSET
    seed: int | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        kind = self.kind.value

        iterations: int | None | Unset
        if isinstance(self.iterations, Unset):
            iterations = UNSET
        else:
            iterations = self.iterations

        objects: list[str] | None | Unset
        if isinstance(self.objects, Unset):
            objects = UNSET
        elif isinstance(self.objects, list):
            objects = self.objects

        else:
            objects = self.objects

        oep_seed: int | None | Unset
        if isinstance(self.oep_seed, Unset):
            oep_seed = UNSET
        else:
            oep_seed = self.oep_seed

        seed: int | None | Unset
        if isinstance(self.seed, Unset):
            seed = UNSET
        else:
            seed = self.seed

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "kind": kind,
            }
        )
        if iterations is not UNSET:
            field_dict["iterations"] = iterations
        if objects is not UNSET:
            field_dict["objects"] = objects
        if oep_seed is not UNSET:
            field_dict["oep_seed"] = oep_seed
        if seed is not UNSET:
            field_dict["seed"] = seed

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        kind = BaselineKind(d.pop("kind"))

        def _parse_iterations(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        iterations = _parse_iterations(d.pop("iterations", UNSET))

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

        def _parse_oep_seed(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        oep_seed = _parse_oep_seed(d.pop("oep_seed", UNSET))

        def _parse_seed(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        seed = _parse_seed(d.pop("seed", UNSET))

        baseline_overrides = cls(
            kind=kind,
            iterations=iterations,
            objects=objects,
            oep_seed=oep_seed,
            seed=seed,
        )

        return baseline_overrides
