"""Live sessions: simulations the server holds and runs in the background.
Shared by the REST API and the viewer; no web code here either."""
