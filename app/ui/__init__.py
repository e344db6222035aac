"""The browser 3D viewer (viser): one scene per live session."""
