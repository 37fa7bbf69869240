# populated by the component's work
