/// <reference types="vitest/config" />
import { defineConfig } from "vite";
import react from "@vitejs/plugin-react";

// `npm run dev` proxies the API, the websocket and the meshcat script to `touchline serve`.
const server = "http://127.0.0.1:8000";
export default defineConfig({
  plugins: [react()],
  server: {
    proxy: {
      "/api": server,
      "/meshcat": server,
      "/ws": { target: server, ws: true },
    },
  },
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 1500 },
  // `npm test`: unit tests of the pure logic, next to it (src/**/*.test.ts; no DOM). The build never
  // bundles them: nothing the app imports imports a test.
  // css.include: the panel-stylesheet check (panels/styles.test.ts) reads the sheets as text (?raw)
  test: { include: ["src/**/*.test.ts"], environment: "node", css: { include: [/\/panels\/.*\.css/] } },
});
