// The typed API client in src/client/, generated from the FastAPI app's OpenAPI schema
// (scripts/web.sh gen dumps it without a server). Never edit src/client/ by hand:
// `make lint` regenerates it into a temporary folder and fails when the two differ.
import { defineConfig } from '@hey-api/openapi-ts';

export default defineConfig({
  input: process.env.SIDEWALK_OPENAPI ?? 'openapi.json',
  output: { path: process.env.SIDEWALK_CLIENT_OUT ?? 'src/client' },
  plugins: ['@hey-api/client-fetch', '@hey-api/typescript', '@hey-api/sdk', '@tanstack/react-query'],
});
