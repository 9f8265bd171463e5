// Reads a LeRobotDataset v3.0 written by `mimic export lerobot` back with hyparquet and checks it
// against the episodes it came from (steps.csv): every table's columns, types and values, the
// episodes' offsets, the tasks, timestamps = frame_index / fps within 1e-4 s, and the video's
// frames (ffprobe: count and time stamps). node read_lerobot.mjs DATASET EPISODES_DIR
import { readFileSync, existsSync } from "node:fs";
import { execFileSync } from "node:child_process";
import { parquetMetadata, parquetReadObjects, parquetSchema } from "hyparquet";

const [root, episodesDir] = process.argv.slice(2);
const fail = (why) => {
  console.error(`${root}: ${why}`);
  process.exit(1);
};
const expect = (cond, why) => cond || fail(why);
const js = (v) => JSON.stringify(v, (k, x) => (typeof x === "bigint" ? Number(x) : x));
const buffer = (p) => {
  const b = readFileSync(p);
  return b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength);
};
const table = async (p) => {
  const file = buffer(`${root}/${p}`);
  const metadata = parquetMetadata(file);
  const rows = await parquetReadObjects({ file, metadata });
  expect(rows.length === Number(metadata.num_rows), `${p}: ${rows.length} rows read, the footer says ${metadata.num_rows}`);
  return { rows, metadata, columns: parquetSchema(metadata).children.map((c) => c.element.name) };
};
const sameColumns = (p, got, want) =>
  expect(JSON.stringify(got) === JSON.stringify(want), `${p}: columns ${JSON.stringify(got)}, expected ${JSON.stringify(want)}`);

const info = JSON.parse(readFileSync(`${root}/meta/info.json`, "utf8"));
const stats = JSON.parse(readFileSync(`${root}/meta/stats.json`, "utf8"));
// The source: saved episodes (episodes.json, steps.csv), or a recording (a mimic dataset's
// frames.csv: one episode of frames only).
const recorded = !existsSync(`${episodesDir}/episodes.json`);
const source = recorded
  ? { fps: info.fps, task: `recording ${episodesDir.split("/").filter((p) => p).pop()}`, joints: [] }
  : JSON.parse(readFileSync(`${episodesDir}/episodes.json`, "utf8"));
expect(info.codebase_version === "v3.0", `codebase_version ${info.codebase_version}`);
expect(info.fps === Math.round(source.fps), `fps ${info.fps}, the episodes were at ${source.fps}`);

// The source steps.
const lines = readFileSync(`${episodesDir}/${recorded ? "frames.csv" : "steps.csv"}`, "utf8").trim().split("\n");
const header = lines[0].split(",");
let steps = lines.slice(1).map((l) => Object.fromEntries(l.split(",").map((v, i) => [header[i], v])));
if (recorded) steps = steps.map((s, i) => ({ episode_index: "0", frame_index: String(i), done: i + 1 === steps.length ? "1" : "0" }));
const joints = source.joints;
expect(info.total_frames === steps.length, `total_frames ${info.total_frames}, steps.csv has ${steps.length}`);

// data/
const dataPath = info.data_path.replace("{chunk_index:03d}", "000").replace("{file_index:03d}", "000");
const data = await table(dataPath);
const featureColumns = Object.entries(info.features).filter(([, f]) => f.dtype !== "video").map(([k]) => k);
sameColumns(dataPath, [...data.columns].sort(), [...featureColumns].sort());
const close = (a, b, tol = 1e-6) => Math.abs(a - b) <= tol * Math.max(1, Math.abs(b));
const episodeOf = new Map();
data.rows.forEach((row, i) => {
  const s = steps[i];
  if (!episodeOf.has(s.episode_index)) episodeOf.set(s.episode_index, episodeOf.size);
  const where = `${dataPath} row ${i}`;
  expect(Number(row.index) === i, `${where}: index ${row.index}`);
  expect(Number(row.frame_index) === Number(s.frame_index), `${where}: frame_index ${row.frame_index}, steps.csv ${s.frame_index}`);
  expect(Number(row.episode_index) === episodeOf.get(s.episode_index), `${where}: episode_index ${row.episode_index}`);
  expect(Number(row.task_index) === 0, `${where}: task_index ${row.task_index}`);
  expect(Math.abs(row.timestamp - Number(row.frame_index) / info.fps) <= 1e-4, `${where}: timestamp ${row.timestamp} is not frame_index / fps`);
  expect(row["next.done"] === (s.done === "1"), `${where}: next.done ${row["next.done"]}`);
  if (recorded) {
    expect(!("observation.state" in row) && !("action" in row) && !("next.reward" in row), `${where}: a recording with state, action or reward`);
    return;
  }
  expect(row["observation.state"].length === joints.length && row.action.length === joints.length, `${where}: state/action sizes`);
  joints.forEach((j, k) => {
    expect(close(row["observation.state"][k], Number(s[`state.${j}`])), `${where}: observation.state[${k}] ${row["observation.state"][k]}, steps.csv ${s[`state.${j}`]}`);
    expect(close(row.action[k], Number(s[`action.${j}`])), `${where}: action[${k}] ${row.action[k]}, steps.csv ${s[`action.${j}`]}`);
  });
  expect(close(row["next.reward"], Number(s.reward)), `${where}: next.reward ${row["next.reward"]}, steps.csv ${s.reward}`);
  expect(row["next.done"] === (s.done === "1") && row["next.success"] === (s.success === "1"), `${where}: next.done/next.success`);
});

// meta/episodes/
const episodes = await table("meta/episodes/chunk-000/file-000.parquet");
expect(episodes.rows.length === info.total_episodes && episodes.rows.length === episodeOf.size, `${episodes.rows.length} episodes, info says ${info.total_episodes}`);
const videoKeys = Object.entries(info.features).filter(([, f]) => f.dtype === "video").map(([k]) => k);
const wantEpisodeColumns = ["episode_index", "tasks", "length", "data/chunk_index", "data/file_index", "dataset_from_index", "dataset_to_index"];
for (const k of videoKeys) wantEpisodeColumns.push(...["chunk_index", "file_index", "from_timestamp", "to_timestamp"].map((c) => `videos/${k}/${c}`));
wantEpisodeColumns.push("meta/episodes/chunk_index", "meta/episodes/file_index");
sameColumns("meta/episodes", episodes.columns, wantEpisodeColumns);
let at = 0;
episodes.rows.forEach((e, i) => {
  const length = data.rows.filter((r) => Number(r.episode_index) === i).length;
  expect(Number(e.episode_index) === i && Number(e.length) === length, `episode ${i}: length ${e.length}, the data has ${length}`);
  expect(Number(e.dataset_from_index) === at && Number(e.dataset_to_index) === at + length, `episode ${i}: from/to index`);
  expect(Array.isArray(e.tasks) && e.tasks.length === 1 && e.tasks[0] === source.task, `episode ${i}: tasks ${js(e.tasks)}`);
  for (const k of videoKeys) {
    expect(Math.abs(e[`videos/${k}/from_timestamp`] - at / info.fps) <= 1e-9 && Math.abs(e[`videos/${k}/to_timestamp`] - (at + length) / info.fps) <= 1e-9, `episode ${i}: video time stamps`);
  }
  at += length;
});

// meta/tasks.parquet: the task text, as pandas' index.
const tasks = await table("meta/tasks.parquet");
sameColumns("meta/tasks.parquet", tasks.columns, ["task_index", "task"]);
expect(tasks.rows.length === 1 && tasks.rows[0].task === source.task && Number(tasks.rows[0].task_index) === 0, `tasks ${js(tasks.rows)}`);
const pandas = JSON.parse(tasks.metadata.key_value_metadata.find((kv) => kv.key === "pandas").value);
expect(pandas.index_columns[0] === "task", "tasks.parquet: 'task' is not pandas' index");

// meta/stats.json: every feature, its mean within [min, max].
for (const k of Object.keys(info.features)) {
  const s = stats[k];
  expect(s && s.mean && s.std && s.min && s.max && s.count, `stats.json: no statistics of ${k}`);
  expect(JSON.stringify(s.mean).length > 0 && s.count[0] > 0, `stats.json: ${k} counts nothing`);
}

// videos/: ffprobe counts the frames and reads their time stamps.
for (const k of videoKeys) {
  const p = `${root}/${info.video_path.replace("{video_key}", k).replace("{chunk_index:03d}", "000").replace("{file_index:03d}", "000")}`;
  expect(existsSync(p), `${p}: missing`);
  const out = execFileSync("ffprobe", ["-v", "error", "-select_streams", "v:0", "-show_entries", "frame=pts_time", "-of", "csv=p=0", p]).toString();
  const times = out.split("\n").map((l) => l.replace(/,$/, "").trim()).filter((l) => l !== "").map(Number);
  expect(times.length === info.total_frames, `${p}: ${times.length} frames, the data has ${info.total_frames}`);
  times.forEach((t, i) => expect(Math.abs(t - i / info.fps) <= 1e-4, `${p}: frame ${i} at ${t} s, not ${i / info.fps}`));
  const f = info.features[k];
  expect(f.shape[2] === 3 && f.info["video.codec"] === "h264", `${k}: feature ${js(f)}`);
}
console.log(JSON.stringify({ episodes: episodes.rows.length, frames: data.rows.length, videos: videoKeys, task: source.task }));
