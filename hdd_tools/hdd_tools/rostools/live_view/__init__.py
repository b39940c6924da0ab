"""Live view of a running loop: a Foxglove WebSocket server (foxglove-sdk) and a small self-hosted plot page.

    ros2 run hdd_tools live_view            # then Foxglove: Open connection -> ws://localhost:8765
                                            # or a browser: http://localhost:8080/

channels.py  which topics are streamed, with which schema (ros2msg + cdr, as foxglove_bridge does); no rclpy
decimation.py  stamps and sample indices of the bytes, the plot page's batches; no rclpy
parameters.py  the Parameters capability: Foxglove get/set -> the nodes' own get/set_parameters services
node.py       the rclpy node: subscribes on demand, forwards the latest message of each topic at the display rate
web.py        the HTTP server of the plot page (hdd_tools/web/, uPlot from npm)
main.py       command line (`ros2 run hdd_tools live_view`)
"""
