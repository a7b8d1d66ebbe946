from http import HTTPStatus
from io import BytesIO
from typing import Any, cast
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.error_body import ErrorBody
from ...models.failure_frame_camera import FailureFrameCamera
from ...types import UNSET, File, Response, Unset


def _get_kwargs(
    id: int,
    *,
    camera: FailureFrameCamera | Unset = UNSET,
    step: int | Unset = UNSET,
    size: int | Unset = UNSET,
) -> dict[str, Any]:

    params: dict[str, Any] = {}

    json_camera: str | Unset = UNSET
    if not isinstance(camera, Unset):
        json_camera = camera.value

    params["camera"] = json_camera

    params["step"] = step

    params["size"] = size

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/api/v1/failures/{id}/frame".format(
            id=quote(str(id), safe=""),
        ),
        "params": params,
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Any | ErrorBody | File | None:
    if response.status_code == 200:
        response_200 = File(payload=BytesIO(response.content))

        return response_200

    if response.status_code == 304:
        response_304 = cast(Any, None)
        return response_304

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 404:
        response_404 = ErrorBody.from_dict(response.json())

        return response_404

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 422:
        response_422 = ErrorBody.from_dict(response.json())

        return response_422

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[Any | ErrorBody | File]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    camera: FailureFrameCamera | Unset = UNSET,
    step: int | Unset = UNSET,
    size: int | Unset = UNSET,
) -> Response[Any | ErrorBody | File]:
    """One camera image of a failed attempt's step (as `/trajectories/{id}/frame`; 404 until
    `POST /failures/{id}/replay` has made its trajectory).

    Args:
        id (int):
        camera (FailureFrameCamera | Unset):
        step (int | Unset):
        size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | ErrorBody | File]
    """

    kwargs = _get_kwargs(
        id=id,
        camera=camera,
        step=step,
        size=size,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    camera: FailureFrameCamera | Unset = UNSET,
    step: int | Unset = UNSET,
    size: int | Unset = UNSET,
) -> Any | ErrorBody | File | None:
    """One camera image of a failed attempt's step (as `/trajectories/{id}/frame`; 404 until
    `POST /failures/{id}/replay` has made its trajectory).

    Args:
        id (int):
        camera (FailureFrameCamera | Unset):
        step (int | Unset):
        size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | ErrorBody | File
    """

    return sync_detailed(
        id=id,
        client=client,
        camera=camera,
        step=step,
        size=size,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    camera: FailureFrameCamera | Unset = UNSET,
    step: int | Unset = UNSET,
    size: int | Unset = UNSET,
) -> Response[Any | ErrorBody | File]:
    """One camera image of a failed attempt's step (as `/trajectories/{id}/frame`; 404 until
    `POST /failures/{id}/replay` has made its trajectory).

    Args:
        id (int):
        camera (FailureFrameCamera | Unset):
        step (int | Unset):
        size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | ErrorBody | File]
    """

    kwargs = _get_kwargs(
        id=id,
        camera=camera,
        step=step,
        size=size,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    camera: FailureFrameCamera | Unset = UNSET,
    step: int | Unset = UNSET,
    size: int | Unset = UNSET,
) -> Any | ErrorBody | File | None:
    """One camera image of a failed attempt's step (as `/trajectories/{id}/frame`; 404 until
    `POST /failures/{id}/replay` has made its trajectory).

    Args:
        id (int):
        camera (FailureFrameCamera | Unset):
        step (int | Unset):
        size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | ErrorBody | File
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
            camera=camera,
            step=step,
            size=size,
        )
    ).parsed
