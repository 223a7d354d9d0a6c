// Every shared-memory table of the selected robot, live, generic from the schema in each segment.
// Arrays whose schema names their elements (the 22 joints of dcm.*) show one labelled cell per
// element; angles can be shown in degrees; the filter also finds element labels ("LKnee").
import { useEffect, useMemo, useState } from "react";
import { api } from "../../api";
import { useStore } from "../../store";
import { stream, type Json } from "../../stream";
import { fmt, matchField, shownField, shownUnit, type FieldSchema } from "./format";
import "./shm.css";

type TableSchema = { table: string; desc: string; fields: FieldSchema[] };

const DEGREES_KEY = "touchline.shm.degrees";

function Value({ table, field, value, show, degrees }: {
  table: string; field: FieldSchema; value: any; show: "all" | number[]; degrees: boolean;
}) {
  const shown = shownField(value, field, degrees);
  const labels = field.labels ?? [];
  if (!labels.length || !Array.isArray(shown)) {
    return (
      <td className="value" data-field={`${table}.${field.name}`}>
        {fmt(shown)}
      </td>
    );
  }
  const indices = show === "all" ? labels.map((_, i) => i) : show;
  return (
    <td className="value" data-field={`${table}.${field.name}`}>
      <div className="elements">
        {indices.map((i) => (
          <span key={i} className="element" data-element={labels[i]} title={`${field.name}[${i}] ${labels[i]}`}>
            <span className="label">{labels[i]}</span>
            <span className="num">{fmt(shown[i])}</span>
          </span>
        ))}
      </div>
    </td>
  );
}

function Table({ robot, schema, filter, rate, degrees }: {
  robot: string; schema: TableSchema; filter: string; rate: number; degrees: boolean;
}) {
  const [values, setValues] = useState<Json>({});
  const [open, setOpen] = useState(true);
  const [writes, setWrites] = useState(0);
  useEffect(() => {
    if (!open) return;
    return stream.subscribe(
      `shm/${robot}/${schema.table}`,
      (m) => {
        if (m.values) setValues(m.values);
        setWrites(m.write_count ?? 0);
      },
      rate,
    );
  }, [robot, schema.table, open, rate]);
  const rows = schema.fields.flatMap((x) => {
    const show = matchField(x, schema.table, filter);
    return show === null ? [] : [{ field: x, show }];
  });
  if (!rows.length) return null;
  return (
    <section className="shm-table" data-table={schema.table}>
      <h3 onClick={() => setOpen(!open)}>
        {open ? "▾" : "▸"} {schema.table} <span className="muted">{schema.desc} · {writes} writes</span>
      </h3>
      {open && (
        <table>
          <tbody>
            {rows.map(({ field: x, show }) => (
              <tr key={x.name} title={x.desc}>
                <td className="name">
                  {x.name}
                  {x.shape.length ? <span className="muted">[{x.shape.join("×")}]</span> : null}
                </td>
                <Value table={schema.table} field={x} value={values[x.name]} show={show} degrees={degrees} />
                <td className="unit">{shownUnit(x.unit, degrees)}</td>
              </tr>
            ))}
          </tbody>
        </table>
      )}
    </section>
  );
}

export default function ShmPanel() {
  const robot = useStore((s) => s.selected);
  const generation = useStore((s) => s.status?.generation);
  const [tables, setTables] = useState<TableSchema[]>([]);
  const [error, setError] = useState("");
  const [filter, setFilter] = useState("");
  const [rate, setRate] = useState(10);
  const [degrees, setDegrees] = useState(() => localStorage.getItem(DEGREES_KEY) === "1");
  useEffect(() => {
    api("GET", `/api/shm/${robot}`)
      .then((r) => {
        setTables(r.tables);
        setError("");
      })
      .catch((e) => setError(e.message));
  }, [robot, generation]);
  const sorted = useMemo(() => [...tables].sort((a, b) => a.table.localeCompare(b.table)), [tables]);
  const toggleDegrees = (on: boolean) => {
    localStorage.setItem(DEGREES_KEY, on ? "1" : "0");
    setDegrees(on);
  };
  return (
    <div className="shm">
      <div className="shm-toolbar">
        <strong>{robot}</strong>
        <input
          placeholder="filter: table, field or joint (e.g. LKnee)…"
          value={filter}
          onChange={(e) => setFilter(e.target.value)}
          data-testid="shm-filter"
        />
        <label title="show angles (rad, rad/s) in degrees">
          <input type="checkbox" checked={degrees} onChange={(e) => toggleDegrees(e.target.checked)}
            data-testid="shm-degrees" />
          degrees
        </label>
        <label>
          <select value={rate} onChange={(e) => setRate(Number(e.target.value))}>
            {[1, 5, 10, 30, 100].map((r) => (
              <option key={r} value={r}>
                {r} Hz
              </option>
            ))}
          </select>
        </label>
      </div>
      {error && <div className="error">{error}</div>}
      {sorted.map((t) => (
        <Table key={t.table} robot={robot} schema={t} filter={filter} rate={rate} degrees={degrees} />
      ))}
      {filter && !sorted.some((t) => t.fields.some((x) => matchField(x, t.table, filter) !== null)) && (
        <div className="muted">no table, field or element matches “{filter}”</div>
      )}
    </div>
  );
}
