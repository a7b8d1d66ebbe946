// The environment catalog (E) the flywheel varies: the twelve environments of `/environments`,
// each with a thumbnail rendered by the server (the bundled grasp seed in that environment's look)
// and its look spelled out: light, ambient, table and background colour and texture.

import { get, imageUrl, pool } from "./api.js";
import { h, clear } from "./ui.js";

/** An sRGB colour in 0..1 as CSS. */
const css = ([r, g, b]) => `rgb(${Math.round(255 * r)}, ${Math.round(255 * g)}, ${Math.round(255 * b)})`;
const swatch = (c) => h("span.swatch", { style: { background: css(c) }, title: css(c) });

function texture(t) {
  if (!t || t.kind === "plain") return "plain";
  const size = t.size ?? t.scale;
  return `${t.kind} (${t.size != null ? "size" : "scale"} ${size}, contrast ${t.contrast})`;
}

function card(env, img) {
  const { look } = env;
  const l = look.lighting;
  const dir = l.direction.map((v) => v.toFixed(1)).join(", ");
  return h("figure.env-card", { dataset: { envId: env.id } },
    h("div.env-thumb", img),
    h("figcaption",
      h("div.env-name", h("span.mono", `#${env.id}`), " ", env.name),
      h("dl.kv.small",
        h("dt", "table"), h("dd", swatch(look.table_color), texture(look.table_texture)),
        h("dt", "background"), h("dd", swatch(look.background_color), texture(look.background_texture)),
        h("dt", "light"), h("dd", swatch(l.color), `intensity ${l.intensity}, from (${dir})`),
        h("dt", "ambient"), h("dd", String(look.ambient)),
        h("dt", "table top"), h("dd", `${env.table_height_m} m, friction ${env.table_friction}`))));
}

export async function render(main) {
  const envs = await get("/environments");
  const abort = new AbortController();
  const urls = [];
  const imgs = envs.map((e) => h("img.env-img", { alt: `environment ${e.name}`, width: 224, height: 224 }));
  clear(main,
    h("div.page-head", h("div", h("h1", "Environments"),
      h("span.sub", `${envs.length} environments (E): each thumbnail is the grasp seed's first step from the front camera in that look`))),
    h("div.env-grid#environments", envs.map((e, i) => card(e, imgs[i]))));
  pool(envs.map((e, i) => async () => {
    try {
      const u = await imageUrl(`/environments/${e.id}/thumbnail.png`, { signal: abort.signal });
      if (abort.signal.aborted) { URL.revokeObjectURL(u); return; }
      urls.push(u);
      imgs[i].src = u;
    } catch (err) {
      if (err.name !== "AbortError") imgs[i].replaceWith(h("div.msg.error", `no thumbnail: ${err.message}`));
    }
  }));
  return () => {
    abort.abort();
    for (const u of urls) URL.revokeObjectURL(u);
  };
}
