from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.ablation import Ablation
from ..models.aep_objects import AepObjects
from ..types import UNSET, Unset

T = TypeVar("T", bound="FlywheelOverrides")


@_attrs_define
class FlywheelOverrides:
    """Overrides of a flywheel job, the knobs of `dexfly flywheel`.

    Attributes:
        ablation (Ablation | None | Unset):
        aep_objects (AepObjects | None | Unset):
        iterations (int | None | Unset): Iterations (default: the preset's; at most 10).
        keep_failed (bool | None | Unset): Keep the trajectories of failed A_EP attempts and rollouts for the failure
            browser's
            replay (`dexfly flywheel --keep-failed`; default: off, a failed A_EP attempt is then
            simulated again from its seed and scenario when replayed).
        objects (list[str] | None | Unset): Uploaded objects to introduce (their keys, e.g. `u3_mug`; offline, `dexfly
            flywheel
            --object-file FILE`): `T_O(1)` begins with them, so iteration 1's policy is tested on
            them, its rollouts collect them (with `aep_objects: introduced`, `D_2`'s A_EP also edits
            onto them) and `T_OEP` draws from them. Each must be ready and made for the job's task.
        oep_seed (int | None | Unset): Seed of the final `T_OEP` (`dexfly flywheel --oep-seed`; default: the preset's
            per
            task). It must differ from the development set's seed.
        seed (int | None | Unset): Run seed (default 0); every stage's seed derives from it.
    """

    ablation: Ablation | None | Unset = UNSET
    aep_objects: AepObjects | None | Unset = UNSET
    iterations: int | None | Unset = UNSET
    keep_failed: bool | None | Unset = UNSET
    objects: list[str] | None | Unset = UNSET
    oep_seed: int | None | Unset = UNSET
    seed: int | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        ablation: None | str | Unset
        if isinstance(self.ablation, Unset):
            ablation = UNSET
        elif isinstance(self.ablation, Ablation):
            ablation = self.ablation.value
        else:
            ablation = self.ablation

        aep_objects: None | str | Unset
        if isinstance(self.aep_objects, Unset):
            aep_objects = UNSET
        elif isinstance(self.aep_objects, AepObjects):
            aep_objects = self.aep_objects.value
        else:
            aep_objects = self.aep_objects

        iterations: int | None | Unset
        if isinstance(self.iterations, Unset):
            iterations = UNSET
        else:
            iterations = self.iterations

        keep_failed: bool | None | Unset
        if isinstance(self.keep_failed, Unset):
            keep_failed = UNSET
        else:
            keep_failed = self.keep_failed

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

        field_dict.update({})
        if ablation is not UNSET:
            field_dict["ablation"] = ablation
        if aep_objects is not UNSET:
            field_dict["aep_objects"] = aep_objects
        if iterations is not UNSET:
            field_dict["iterations"] = iterations
        if keep_failed is not UNSET:
            field_dict["keep_failed"] = keep_failed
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

        def _parse_ablation(data: object) -> Ablation | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                ablation_type_0 = Ablation(data)

                return ablation_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Ablation | None | Unset, data)

        ablation = _parse_ablation(d.pop("ablation", UNSET))

        def _parse_aep_objects(data: object) -> AepObjects | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                aep_objects_type_0 = AepObjects(data)

                return aep_objects_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(AepObjects | None | Unset, data)

        aep_objects = _parse_aep_objects(d.pop("aep_objects", UNSET))

        def _parse_iterations(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        iterations = _parse_iterations(d.pop("iterations", UNSET))

        def _parse_keep_failed(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        keep_failed = _parse_keep_failed(d.pop("keep_failed", UNSET))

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

        flywheel_overrides = cls(
            ablation=ablation,
            aep_objects=aep_objects,
            iterations=iterations,
            keep_failed=keep_failed,
            objects=objects,
            oep_seed=oep_seed,
            seed=seed,
        )

        return flywheel_overrides
