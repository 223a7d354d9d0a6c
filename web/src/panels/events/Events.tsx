// Log lines, warnings and errors from the server (e.g. a robot whose software raised).
import { useEffect, useState } from "react";
import { stream, type Json } from "../../stream";
import "./events.css";

export default function Events() {
  const [events, setEvents] = useState<Json[]>([]);
  useEffect(() => stream.subscribe("events", (e) => setEvents((old) => [...old.slice(-199), e])), []);
  return (
    <div className="events">
      {events.length === 0 && <div className="muted">no events yet</div>}
      {[...events].reverse().map((e, i) => (
        <div key={i} className={`event ${e.level}`} title={e.detail ?? ""}>
          <span className="t">{e.time_s.toFixed(2)} s</span> <span className="lvl">{e.level}</span> {e.message}
        </div>
      ))}
    </div>
  );
}
