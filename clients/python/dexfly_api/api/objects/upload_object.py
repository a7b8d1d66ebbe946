from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.error_body import ErrorBody
from ...models.mesh_form import MeshForm
from ...models.object_accepted import ObjectAccepted
from ...models.upload_object_format import UploadObjectFormat
from ...types import UNSET, Response, Unset


def _get_kwargs(
    *,
    body: MeshForm,
    name: str | Unset = UNSET,
    category: str | Unset = UNSET,
    tasks: str | Unset = UNSET,
    mass_kg: float | Unset = UNSET,
    density_kg_m3: float | Unset = UNSET,
    friction: float | Unset = UNSET,
    restitution: float | Unset = UNSET,
    units: str | Unset = UNSET,
    format_: UploadObjectFormat | Unset = UNSET,
    preset: str | Unset = UNSET,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    params: dict[str, Any] = {}

    params["name"] = name

    params["category"] = category

    params["tasks"] = tasks

    params["mass_kg"] = mass_kg

    params["density_kg_m3"] = density_kg_m3

    params["friction"] = friction

    params["restitution"] = restitution

    params["units"] = units

    json_format_: str | Unset = UNSET
    if not isinstance(format_, Unset):
        json_format_ = format_.value

    params["format"] = json_format_

    params["preset"] = preset

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/api/v1/objects",
        "params": params,
    }

    _kwargs["files"] = body.to_multipart()

    headers["Content-Type"] = "multipart/form-data; boundary=+++"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | ObjectAccepted | None:
    if response.status_code == 202:
        response_202 = ObjectAccepted.from_dict(response.json())

        return response_202

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = ErrorBody.from_dict(response.json())

        return response_401

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 413:
        response_413 = ErrorBody.from_dict(response.json())

        return response_413

    if response.status_code == 415:
        response_415 = ErrorBody.from_dict(response.json())

        return response_415

    if response.status_code == 422:
        response_422 = ErrorBody.from_dict(response.json())

        return response_422

    if response.status_code == 429:
        response_429 = ErrorBody.from_dict(response.json())

        return response_429

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if response.status_code == 507:
        response_507 = ErrorBody.from_dict(response.json())

        return response_507

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[ErrorBody | ObjectAccepted]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: MeshForm,
    name: str | Unset = UNSET,
    category: str | Unset = UNSET,
    tasks: str | Unset = UNSET,
    mass_kg: float | Unset = UNSET,
    density_kg_m3: float | Unset = UNSET,
    friction: float | Unset = UNSET,
    restitution: float | Unset = UNSET,
    units: str | Unset = UNSET,
    format_: UploadObjectFormat | Unset = UNSET,
    preset: str | Unset = UNSET,
) -> Response[ErrorBody | ObjectAccepted]:
    """Upload an object's mesh; its preparation job makes it a catalog entry.

    Args:
        name (str | Unset):
        category (str | Unset):
        tasks (str | Unset):
        mass_kg (float | Unset):
        density_kg_m3 (float | Unset):
        friction (float | Unset):
        restitution (float | Unset):
        units (str | Unset):
        format_ (UploadObjectFormat | Unset):
        preset (str | Unset):
        body (MeshForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | ObjectAccepted]
    """

    kwargs = _get_kwargs(
        body=body,
        name=name,
        category=category,
        tasks=tasks,
        mass_kg=mass_kg,
        density_kg_m3=density_kg_m3,
        friction=friction,
        restitution=restitution,
        units=units,
        format_=format_,
        preset=preset,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient,
    body: MeshForm,
    name: str | Unset = UNSET,
    category: str | Unset = UNSET,
    tasks: str | Unset = UNSET,
    mass_kg: float | Unset = UNSET,
    density_kg_m3: float | Unset = UNSET,
    friction: float | Unset = UNSET,
    restitution: float | Unset = UNSET,
    units: str | Unset = UNSET,
    format_: UploadObjectFormat | Unset = UNSET,
    preset: str | Unset = UNSET,
) -> ErrorBody | ObjectAccepted | None:
    """Upload an object's mesh; its preparation job makes it a catalog entry.

    Args:
        name (str | Unset):
        category (str | Unset):
        tasks (str | Unset):
        mass_kg (float | Unset):
        density_kg_m3 (float | Unset):
        friction (float | Unset):
        restitution (float | Unset):
        units (str | Unset):
        format_ (UploadObjectFormat | Unset):
        preset (str | Unset):
        body (MeshForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | ObjectAccepted
    """

    return sync_detailed(
        client=client,
        body=body,
        name=name,
        category=category,
        tasks=tasks,
        mass_kg=mass_kg,
        density_kg_m3=density_kg_m3,
        friction=friction,
        restitution=restitution,
        units=units,
        format_=format_,
        preset=preset,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: MeshForm,
    name: str | Unset = UNSET,
    category: str | Unset = UNSET,
    tasks: str | Unset = UNSET,
    mass_kg: float | Unset = UNSET,
    density_kg_m3: float | Unset = UNSET,
    friction: float | Unset = UNSET,
    restitution: float | Unset = UNSET,
    units: str | Unset = UNSET,
    format_: UploadObjectFormat | Unset = UNSET,
    preset: str | Unset = UNSET,
) -> Response[ErrorBody | ObjectAccepted]:
    """Upload an object's mesh; its preparation job makes it a catalog entry.

    Args:
        name (str | Unset):
        category (str | Unset):
        tasks (str | Unset):
        mass_kg (float | Unset):
        density_kg_m3 (float | Unset):
        friction (float | Unset):
        restitution (float | Unset):
        units (str | Unset):
        format_ (UploadObjectFormat | Unset):
        preset (str | Unset):
        body (MeshForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | ObjectAccepted]
    """

    kwargs = _get_kwargs(
        body=body,
        name=name,
        category=category,
        tasks=tasks,
        mass_kg=mass_kg,
        density_kg_m3=density_kg_m3,
        friction=friction,
        restitution=restitution,
        units=units,
        format_=format_,
        preset=preset,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient,
    body: MeshForm,
    name: str | Unset = UNSET,
    category: str | Unset = UNSET,
    tasks: str | Unset = UNSET,
    mass_kg: float | Unset = UNSET,
    density_kg_m3: float | Unset = UNSET,
    friction: float | Unset = UNSET,
    restitution: float | Unset = UNSET,
    units: str | Unset = UNSET,
    format_: UploadObjectFormat | Unset = UNSET,
    preset: str | Unset = UNSET,
) -> ErrorBody | ObjectAccepted | None:
    """Upload an object's mesh; its preparation job makes it a catalog entry.

    Args:
        name (str | Unset):
        category (str | Unset):
        tasks (str | Unset):
        mass_kg (float | Unset):
        density_kg_m3 (float | Unset):
        friction (float | Unset):
        restitution (float | Unset):
        units (str | Unset):
        format_ (UploadObjectFormat | Unset):
        preset (str | Unset):
        body (MeshForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | ObjectAccepted
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
            name=name,
            category=category,
            tasks=tasks,
            mass_kg=mass_kg,
            density_kg_m3=density_kg_m3,
            friction=friction,
            restitution=restitution,
            units=units,
            format_=format_,
            preset=preset,
        )
    ).parsed
