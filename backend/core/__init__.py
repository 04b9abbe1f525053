"""What the server is built on: settings, the database, the HTTP protocol options."""
