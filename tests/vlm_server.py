"""A local OpenAI-compatible chat-completions server for the VLM tests: answers, faults and
token usage as each test sets them."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


class FakeVLM:
    """A local chat-completions server whose behaviour each test sets: 'good', 'malformed',
    'schema', 'slow', '429', '500', or a list of these consumed one per request."""

    def __init__(self) -> None:
        self.mode: str | list[str] = "good"
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # noqa: D401 - keep the test output clean
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                fake.requests.append(body)
                fake.headers.append(dict(self.headers))
                mode = fake.mode.pop(0) if isinstance(fake.mode, list) else fake.mode
                if mode == "slow":
                    time.sleep(1.5)
                if mode in ("429", "500"):
                    self.send_response(int(mode))
                    if mode == "429":
                        self.send_header("Retry-After", "0")
                    self.end_headers()
                    return
                text = fake.answer(body) if mode in ("good", "slow") else (
                    "{not json" if mode == "malformed" else json.dumps({"unexpected": 1}))
                prompt = json.dumps(body["messages"])
                payload = json.dumps({"choices": [{"message": {"role": "assistant",
                                                               "content": text}}],
                                      "usage": {"prompt_tokens": len(prompt) // 4,
                                                "completion_tokens": len(text) // 4,
                                                "total_tokens": (len(prompt) + len(text)) // 4}
                                      }).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                self.end_headers()
                self.wfile.write(payload)

        class Server(ThreadingHTTPServer):
            def handle_error(self, request, client_address):  # the slow case: client gone
                pass

        self.server = Server(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    @staticmethod
    def answer(body: dict) -> str:
        prompt = body["messages"][1]["content"][0]["text"]
        if "Which uncovered room" in prompt:
            return "```json\n" + json.dumps({"room_id": "room_b", "reason": "fridge seen"}) + \
                "\n```"
        if "Should it stop" in prompt:
            return json.dumps({"switch": True, "reason": "kitchen next door"})
        if "What kind of room" in prompt:
            return json.dumps({"type": "kitchen", "confidence": 0.9})
        if "What is the" in prompt:
            return json.dumps({"value": "red", "confidence": 0.8})
        return json.dumps({"holds": True, "confidence": 0.7})

    def close(self) -> None:
        self.server.shutdown()
